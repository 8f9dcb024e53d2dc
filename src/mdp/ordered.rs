//! The ordered Gauss-Seidel sweep of the shortest model with 4 actions and bumping slips,
//! compacted and run on two threads, with values bit for bit those of the generic update
//! (`Kernel::update`) in the same order.
//!
//! * **Compact plan.** The sweep visits only the cells it updates (not the goal, not blocked
//!   cells), each as its flat index and one byte that says, per direction, whether the
//!   neighbour is free, blocked or off the map. The self-loop probabilities (and hence the
//!   divisor `1 - gamma p_self` of every action) depend on that byte only, so they come from a
//!   table of 81 entries; a cell whose four neighbours are free needs no division at all
//!   (`x / 1.0 == x`).
//! * **Two threads.** On a 4-connected grid, neighbouring cells differ by exactly one in
//!   their breadth-first move count to the goal (the grid graph is bipartite), so no cell of a
//!   level reads another cell of the same level, and the order of the cells within a level does
//!   not change the values. The grid is cut between two rows, each thread sweeps its side level
//!   by level, and a thread waits for the other only at levels where it has cells next to the
//!   cut (see [`OrderedPlan::solve_parallel`]); the values read are those of the sequential
//!   sweep. The cells cut off from the goal follow the levels, on one thread, in the
//!   sequential order.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// Neighbour kinds, 2 bits per direction (north, south, west, east from the low bits).
const FREE: u8 = 0;
const BLOCKED: u8 = 1;
const OFF: u8 = 2;

/// Per class of neighbourhood: the divisor of each action (up, down, left, right) and whether
/// the action moves at all.
#[derive(Clone, Copy)]
struct ClassRow {
    stay: [f64; 4],
    ok: [bool; 4],
}

/// The same per class, for the branch-free AVX2 update: lanes north, south, west, east for
/// the neighbours, up, down, left, right for the actions.
#[derive(Clone, Copy, Default)]
#[repr(C, align(32))]
struct VecRow {
    /// Offset of each neighbour (0 when it is not free: the cell itself is read, unused).
    off: [i64; 4],
    /// Intended-move contribution when the neighbour is not free: `p_main * -crash` into a
    /// blocked cell, 0 off the map.
    main_const: [f64; 4],
    /// All ones where the neighbour is free.
    free: [i64; 4],
    /// Divisor of each action.
    stay: [f64; 4],
    /// All ones where the action moves at all.
    ok: [i64; 4],
}

/// The compact sweep of one problem.
pub(super) struct OrderedPlan {
    /// Flat indices in sweep order (updated cells only).
    cells: Vec<u32>,
    /// Neighbour kinds of each entry of `cells`.
    class: Vec<u8>,
    /// Start of every breadth-first level in `cells`, and the end of the last one (the cells
    /// that reach the goal are `cells[..levels[last]]`; the rest cannot reach it).
    levels: Vec<u32>,
    table: [ClassRow; 81],
    vtable: Box<[VecRow; 81]>,
    /// Base-3 code of every class byte.
    codes: [u8; 256],
    avx2: bool,
    w: usize,
    pm: f64,
    ps: f64,
    g: f64,
    crash: f64,
    cost: f64,
}

/// Parameters of the shortest model the sweep needs.
pub(super) struct Params {
    pub w: usize,
    pub h: usize,
    pub p_main: f64,
    pub p_slip: f64,
    pub gamma: f64,
    pub crash: f64,
    pub resolution: f64,
}

impl OrderedPlan {
    /// The sweep of `Sweep::Ordered` (the order of `distance_order`: the cells that reach the
    /// goal by breadth-first level, index order within a level; then those cut off from it,
    /// breadth first from the ones next to a blocked cell), over the cells it updates (not the
    /// goal, not blocked cells). `steps`: the breadth-first move counts (`u32::MAX`
    /// unreachable).
    pub(super) fn new(p: &Params, blocked: &super::Mask, goal: usize, steps: &[u32]) -> Self {
        let (w, h) = (p.w, p.h);
        let n = w * h;
        let kind = |j: Option<usize>| match j {
            None => OFF,
            Some(j) if blocked[j] => BLOCKED,
            Some(_) => FREE,
        };
        // Counting sort of the updated reachable cells by level.
        let max = steps
            .iter()
            .filter(|&&d| d != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0) as usize;
        let mut start = vec![0u32; max + 2];
        let mut reach = 0usize;
        let mut cut_off = 0usize;
        for (i, &d) in steps.iter().enumerate() {
            if d != u32::MAX {
                if i != goal {
                    start[d as usize + 1] += 1;
                    reach += 1;
                }
            } else if !blocked[i] {
                cut_off += 1;
            }
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut cells = vec![0u32; reach];
        {
            let mut fill = start.clone();
            for (i, &d) in steps.iter().enumerate() {
                if d != u32::MAX && i != goal {
                    cells[fill[d as usize] as usize] = i as u32;
                    fill[d as usize] += 1;
                }
            }
        }
        // Levels: the non-empty runs (the goal's level 0 has no updated cell).
        let mut levels: Vec<u32> = Vec::new();
        for k in 0..=max {
            if start[k + 1] > start[k] {
                levels.push(start[k]);
            }
        }
        levels.push(reach as u32);
        drop(start);
        if cut_off > 0 {
            // As `distance_order`: breadth first from the cut-off cells next to a blocked one,
            // seeds in index order.
            let acts = [(0isize, 1isize), (0, -1), (-1, 0), (1, 0)];
            let nb = |x: usize, (dc, dr): (isize, isize)| {
                let (c, r) = ((x % w) as isize + dc, (x / w) as isize + dr);
                (c >= 0 && r >= 0 && c < w as isize && r < h as isize)
                    .then(|| r as usize * w + c as usize)
            };
            let mut seen = vec![false; n];
            let mut q = std::collections::VecDeque::new();
            for x in 0..n {
                if steps[x] == u32::MAX
                    && !blocked[x]
                    && acts.iter().any(|&a| nb(x, a).is_some_and(|y| blocked[y]))
                {
                    seen[x] = true;
                    q.push_back(x);
                }
            }
            cells.reserve_exact(cut_off);
            while let Some(x) = q.pop_front() {
                cells.push(x as u32);
                for &a in &acts {
                    if let Some(y) = nb(x, a) {
                        if !seen[y] && !blocked[y] && steps[y] == u32::MAX {
                            seen[y] = true;
                            q.push_back(y);
                        }
                    }
                }
            }
            // Cut-off cells of a component without a blocked neighbour, in index order (as the
            // tail of `distance_order`).
            for x in 0..n {
                if steps[x] == u32::MAX && !blocked[x] && !seen[x] {
                    cells.push(x as u32);
                }
            }
        }
        let class: Vec<u8> = cells
            .iter()
            .map(|&i| {
                let i = i as usize;
                let c = i % w;
                let nb = [
                    (i + w < n).then(|| i + w),
                    (i >= w).then(|| i - w),
                    (c > 0).then(|| i - 1),
                    (c + 1 < w).then(|| i + 1),
                ];
                let mut k = 0u8;
                for (d, j) in nb.into_iter().enumerate() {
                    k |= kind(j) << (2 * d);
                }
                k
            })
            .collect();
        let (pm, ps, g) = (p.p_main, p.p_slip, p.gamma);
        let mut table = [ClassRow {
            stay: [1.0; 4],
            ok: [true; 4],
        }; 81];
        for (code, row) in table.iter_mut().enumerate() {
            // code in base 3 over (N, S, W, E).
            let ks = [code % 3, (code / 3) % 3, (code / 9) % 3, (code / 27) % 3];
            for (a, (m, s1, s2)) in [(0, 2, 3), (1, 2, 3), (2, 0, 1), (3, 0, 1)]
                .into_iter()
                .enumerate()
            {
                // As in `Kernel::update4`: a main move off the map stays; a slip off the map or
                // into a blocked cell stays.
                let main_self = if ks[m] == OFF as usize { pm } else { 0.0 };
                let slip_self = |k: usize| if k == FREE as usize { 0.0 } else { ps };
                let p_self = 0.0 + main_self + slip_self(ks[s1]) + slip_self(ks[s2]);
                let stay = 1.0 - g * p_self;
                row.stay[a] = stay;
                row.ok[a] = stay > 1e-12;
            }
        }
        let mut vtable = Box::new([VecRow::default(); 81]);
        let mut codes = [0u8; 256];
        for (k, code) in codes.iter_mut().enumerate() {
            if (0..4).all(|d| (k >> (2 * d)) & 3 != 3) {
                *code = Self::code(k as u8) as u8;
            }
        }
        for (code, vr) in vtable.iter_mut().enumerate() {
            let ks = [code % 3, (code / 3) % 3, (code / 9) % 3, (code / 27) % 3];
            let offs = [w as i64, -(w as i64), -1, 1];
            for d in 0..4 {
                let free = ks[d] == FREE as usize;
                vr.off[d] = if free { offs[d] } else { 0 };
                vr.free[d] = if free { -1 } else { 0 };
                vr.main_const[d] = if ks[d] == BLOCKED as usize {
                    pm * -p.crash
                } else {
                    0.0
                };
                vr.stay[d] = table[code].stay[d];
                vr.ok[d] = if table[code].ok[d] { -1 } else { 0 };
            }
        }
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        Self {
            cells,
            class,
            levels,
            table,
            vtable,
            codes,
            avx2,
            w,
            pm,
            ps,
            g,
            crash: p.crash,
            cost: p.p_main * p.resolution + 2.0 * p.p_slip * p.resolution,
        }
    }

    /// Base-3 code of a class byte.
    #[inline(always)]
    fn code(k: u8) -> usize {
        let d = |s: u32| ((k >> s) & 3) as usize;
        d(0) + 3 * d(2) + 9 * d(4) + 27 * d(6)
    }

    /// The new value of cell `i` with neighbour kinds `k`: the same operations, in the same
    /// order, as `Kernel::update4` (hence as `Kernel::update`).
    ///
    /// # Safety
    /// `v` points to the values of the whole grid and the neighbours of `i` that `k` calls
    /// free or blocked are on the grid.
    #[inline(always)]
    unsafe fn update(&self, v: *const f64, i: usize, k: u8) -> f64 {
        let (w, pm, ps, g) = (self.w, self.pm, self.ps, self.g);
        let cost = self.cost;
        if k == 0 {
            // All four neighbours free: no self-loop, every divisor is exactly 1.
            // SAFETY: the four neighbours are on the grid (free).
            let (xn, xs, xw, xe) = unsafe {
                (
                    g * *v.add(i + w),
                    g * *v.add(i - w),
                    g * *v.add(i - 1),
                    g * *v.add(i + 1),
                )
            };
            let q0 = (0.0 + pm * xn + ps * xw + ps * xe) - cost;
            let q1 = (0.0 + pm * xs + ps * xw + ps * xe) - cost;
            let q2 = (0.0 + pm * xw + ps * xn + ps * xs) - cost;
            let q3 = (0.0 + pm * xe + ps * xn + ps * xs) - cost;
            return q0.max(q1).max(q2).max(q3);
        }
        let off = [i + w, i.wrapping_sub(w), i.wrapping_sub(1), i + 1];
        let mut main = [0.0f64; 4];
        let mut slip = [0.0f64; 4];
        for d in 0..4 {
            match (k >> (2 * d)) & 3 {
                FREE => {
                    // SAFETY: a free neighbour is on the grid.
                    let x = g * unsafe { *v.add(off[d]) };
                    main[d] = pm * x;
                    slip[d] = ps * x;
                }
                BLOCKED => main[d] = pm * -self.crash,
                _ => {}
            }
        }
        let row = &self.table[Self::code(k)];
        let mut best = f64::NEG_INFINITY;
        for (a, (m, s1, s2)) in [(0, 2, 3), (1, 2, 3), (2, 0, 1), (3, 0, 1)]
            .into_iter()
            .enumerate()
        {
            if !row.ok[a] {
                continue;
            }
            let acc = 0.0 + main[m] + slip[s1] + slip[s2];
            let q = (acc - cost) / row.stay[a];
            if q > best {
                best = q;
            }
        }
        best
    }

    /// Updates entries `a..b` of the sweep in order; returns the min and max change.
    ///
    /// # Safety
    /// `v` points to the grid's values; no other thread writes the cells read or written here
    /// meanwhile.
    #[inline(always)]
    unsafe fn run(&self, v: *mut f64, a: usize, b: usize, lo: &mut f64, hi: &mut f64) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (checked in `new`); the rest is forwarded.
            unsafe { self.run_avx2(v, a, b, lo, hi) };
            return;
        }
        // SAFETY: forwarded.
        unsafe { self.run_scalar(v, a, b, lo, hi) }
    }

    /// [`OrderedPlan::run`] with the branch-free AVX2 update: the four neighbours in one
    /// vector, the four actions in another; the operations of [`OrderedPlan::update`] lane by
    /// lane, in the same order (`x / 1.0 == x`, so the divisions by 1 it skips change nothing;
    /// the maximum of four non-NaN numbers does not depend on the order).
    ///
    /// # Safety
    /// As [`OrderedPlan::run`]; the CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&self, v: *mut f64, a: usize, b: usize, lo: &mut f64, hi: &mut f64) {
        use std::arch::x86_64::*;
        let g = _mm256_set1_pd(self.g);
        let pm = _mm256_set1_pd(self.pm);
        let ps = _mm256_set1_pd(self.ps);
        let cost = _mm256_set1_pd(self.cost);
        let zero = _mm256_setzero_pd();
        let ninf = _mm256_set1_pd(f64::NEG_INFINITY);
        let (mut l, mut hh) = (*lo, *hi);
        let cells = &self.cells[a..b];
        let class = &self.class[a..b];
        for (&i, &k) in cells.iter().zip(class) {
            let i = i as usize;
            let row = &self.vtable[self.codes[k as usize] as usize];
            // SAFETY: the offsets of free neighbours stay on the grid, the others are 0;
            // `row` is 32-byte aligned.
            unsafe {
                let o = row.off;
                let p = v.add(i);
                let x = _mm256_set_pd(
                    *p.offset(o[3] as isize),
                    *p.offset(o[2] as isize),
                    *p.offset(o[1] as isize),
                    *p.offset(o[0] as isize),
                );
                let x = _mm256_mul_pd(g, x);
                let free = _mm256_load_pd(row.free.as_ptr() as *const f64);
                let main = _mm256_blendv_pd(
                    _mm256_load_pd(row.main_const.as_ptr()),
                    _mm256_mul_pd(pm, x),
                    free,
                );
                let slip = _mm256_and_pd(_mm256_mul_pd(ps, x), free);
                // Action lanes: up (N, slips W E), down (S; W E), left (W; N S), right (E; N S).
                let s1 = _mm256_permute4x64_pd::<0b00_00_10_10>(slip);
                let s2 = _mm256_permute4x64_pd::<0b01_01_11_11>(slip);
                let acc = _mm256_add_pd(_mm256_add_pd(_mm256_add_pd(zero, main), s1), s2);
                let q = _mm256_div_pd(_mm256_sub_pd(acc, cost), _mm256_load_pd(row.stay.as_ptr()));
                let q = _mm256_blendv_pd(ninf, q, _mm256_load_pd(row.ok.as_ptr() as *const f64));
                let m2 = _mm_max_pd(_mm256_castpd256_pd128(q), _mm256_extractf128_pd::<1>(q));
                let nv = _mm_cvtsd_f64(_mm_max_sd(m2, _mm_unpackhi_pd(m2, m2)));
                let d = nv - *p;
                l = l.min(d);
                hh = hh.max(d);
                *p = nv;
            }
        }
        *lo = l;
        *hi = hh;
    }

    /// [`OrderedPlan::run`] with the scalar update.
    ///
    /// # Safety
    /// As [`OrderedPlan::run`].
    #[inline(always)]
    unsafe fn run_scalar(&self, v: *mut f64, a: usize, b: usize, lo: &mut f64, hi: &mut f64) {
        let (mut l, mut hh) = (*lo, *hi);
        for e in a..b {
            let i = self.cells[e] as usize;
            let k = self.class[e];
            // SAFETY: forwarded from the caller.
            let nv = unsafe { self.update(v, i, k) };
            let old = unsafe { *v.add(i) };
            let d = nv - old;
            l = l.min(d);
            hh = hh.max(d);
            unsafe { *v.add(i) = nv };
        }
        *lo = l;
        *hi = hh;
    }

    /// One sequential sweep; returns the min and max change.
    pub(super) fn sweep(&self, v: &mut [f64]) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        // SAFETY: one thread; `cells` holds indices of `v` whose neighbours named by the class
        // bytes are on the grid.
        unsafe { self.run(v.as_mut_ptr(), 0, self.cells.len(), &mut lo, &mut hi) };
        (lo, hi)
    }

    /// Sweeps until `stop(sweeps, lo, hi)` says so (it is called after every sweep with that
    /// sweep's min and max change) or `max_sweeps` is reached, on two threads; returns the
    /// sweeps done. The values are those of [`OrderedPlan::sweep`].
    ///
    /// The grid is cut between two rows: thread 0 takes the cells below, thread 1 those above,
    /// level by level (within a level the cells are in index order, so each level is one run
    /// of each). Only cells next to the cut read the other thread's cells, so only at a level
    /// where a thread has such cells does it wait, until the other has finished every level
    /// before it: then the other's cells of the level below are updated, and those of the level
    /// above are not (the other waits in turn before it updates them, having cells next to the
    /// cut at that level). The cut is placed at the row, near the median of the cells, with the
    /// fewest free cells on either side of it (a wall with doors), so that few levels wait.
    pub(super) fn solve_parallel(
        &self,
        v: &mut [f64],
        max_sweeps: usize,
        mut stop: impl FnMut(usize, f64, f64) -> bool,
    ) -> usize {
        assert!(v.len() >= self.w);
        let w = self.w;
        let h = v.len() / w;
        let nl = self.levels.len() - 1;
        let reach = self.levels[nl] as usize;
        // Cells to update per row (reachable ones), for the cut.
        let mut per_row = vec![0usize; h];
        for &i in &self.cells[..reach] {
            per_row[i as usize / w] += 1;
        }
        let half = reach / 2;
        let mut acc = 0;
        let mut median = 1;
        for (r, &k) in per_row.iter().enumerate() {
            acc += k;
            if acc >= half {
                median = r.max(1);
                break;
            }
        }
        // Cut s: thread 0 takes rows < s. Around the median (an eighth of the rows either
        // way), the fewest cells in rows s - 1 and s.
        let span = (h / 8).max(1);
        let s_cut = (median.saturating_sub(span).max(1)..=(median + span).min(h - 1))
            .min_by_key(|&s| (per_row[s - 1] + per_row[s], s.abs_diff(median)))
            .unwrap_or(median);
        let cut = (s_cut * w) as u32;
        // Per level: where thread 1's run starts, and whether each thread has cells next to
        // the cut.
        let mut mid = Vec::with_capacity(nl);
        let mut edge = [Vec::with_capacity(nl), Vec::with_capacity(nl)];
        for l in 0..nl {
            let (a, b) = (self.levels[l] as usize, self.levels[l + 1] as usize);
            let run = &self.cells[a..b];
            let m = a + run.partition_point(|&i| i < cut);
            mid.push(m);
            let row = |i: u32| i as usize / w;
            edge[0].push(self.cells[a..m].iter().any(|&i| row(i) + 1 == s_cut));
            edge[1].push(self.cells[m..b].iter().any(|&i| row(i) == s_cut));
        }
        // Per-thread count of levels done (over all sweeps), on separate cache lines.
        #[repr(align(128))]
        struct Pad(AtomicUsize);
        let done = [Pad(AtomicUsize::new(0)), Pad(AtomicUsize::new(0))];
        // End of sweep: the helper's min/max, its arrival count, and the verdict.
        let helper_lo = AtomicU64::new(0);
        let helper_hi = AtomicU64::new(0);
        let arrived = AtomicUsize::new(0);
        let verdict = AtomicUsize::new(0); // sweeps released
        let quit = AtomicBool::new(false);
        struct Ptr(*mut f64);
        // SAFETY: the threads write disjoint cells, and read the other's only as described.
        unsafe impl Sync for Ptr {}
        let ptr = Ptr(v.as_mut_ptr());
        let ptr = &ptr;
        let wait = |cond: &dyn Fn() -> bool| {
            let mut spins = 0u32;
            while !cond() {
                if spins < 4000 {
                    std::hint::spin_loop();
                    spins += 1;
                } else {
                    std::thread::yield_now();
                }
            }
        };
        let levels = &self.levels;
        let (mid, edge) = (&mid, &edge);
        let range = |t: usize, l: usize| {
            if t == 0 {
                (levels[l] as usize, mid[l])
            } else {
                (mid[l], levels[l + 1] as usize)
            }
        };
        // One sweep's levels on thread `t`; returns its min and max change.
        let levels_of = |t: usize, sweep: usize| {
            let me = &done[t].0;
            let other = &done[1 - t].0;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for l in 0..nl {
                let g = sweep * nl + l;
                if edge[t][l] {
                    wait(&|| other.load(Ordering::Acquire) >= g);
                }
                let (a, b) = range(t, l);
                // SAFETY: the cells of `a..b` are this thread's; the other thread's cells they
                // read are in the state of the sequential sweep (see above).
                unsafe { self.run(ptr.0, a, b, &mut lo, &mut hi) };
                me.store(g + 1, Ordering::Release);
            }
            (lo, hi)
        };
        let mut sweeps = 0;
        std::thread::scope(|s| {
            s.spawn(|| {
                let mut sweep = 0usize;
                loop {
                    wait(&|| {
                        verdict.load(Ordering::Acquire) > sweep || quit.load(Ordering::Acquire)
                    });
                    if quit.load(Ordering::Acquire) {
                        return;
                    }
                    let (lo, hi) = levels_of(1, sweep);
                    helper_lo.store(lo.to_bits(), Ordering::Relaxed);
                    helper_hi.store(hi.to_bits(), Ordering::Relaxed);
                    sweep += 1;
                    arrived.store(sweep, Ordering::Release);
                }
            });
            loop {
                if sweeps >= max_sweeps {
                    break;
                }
                verdict.store(sweeps + 1, Ordering::Release);
                let (mut lo, mut hi) = levels_of(0, sweeps);
                // The cells cut off from the goal read only each other: in order, here.
                // SAFETY: the helper touches only reachable cells.
                unsafe { self.run(ptr.0, reach, self.cells.len(), &mut lo, &mut hi) };
                wait(&|| arrived.load(Ordering::Acquire) > sweeps);
                lo = lo.min(f64::from_bits(helper_lo.load(Ordering::Relaxed)));
                hi = hi.max(f64::from_bits(helper_hi.load(Ordering::Relaxed)));
                sweeps += 1;
                if stop(sweeps, lo, hi) {
                    break;
                }
            }
            quit.store(true, Ordering::Release);
        });
        sweeps
    }

    /// Number of updated cells.
    pub(super) fn len(&self) -> usize {
        self.cells.len()
    }
}
