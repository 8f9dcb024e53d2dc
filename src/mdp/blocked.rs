//! Temporal blocking of the paper model's Jacobi sweep (4 actions): several sweeps per pass
//! over the grid, each row of every intermediate sweep computed once it can be and kept in a
//! ring of three rows per sweep, so that a pass reads the value array once and writes it once
//! whatever the number of sweeps in it (a skewed wavefront, as in stencil codes). The two
//! threads take a half of the rows each and recompute the few rows of the other half their
//! later sweeps need (overlapped tiling), so no thread waits for the other within a pass.
//! The payoffs are computed row by row once per pass, into a ring of their own, rather than
//! kept for the whole grid (4 bytes a cell fewer).
//!
//! Every value is computed by the operations of `Kernel::backup`, in the same order (no fused
//! multiply-add), from the values of the previous sweep, so the values are bit for bit those of
//! one Jacobi sweep after another; the min and max of every sweep's change are gathered over
//! the rows each thread owns (each cell counted once), so the stopping rule sees the exact span
//! of every sweep. A pass that overshoots the sweep where the rule holds is redone from its
//! input (which a pass never writes) with fewer sweeps.

/// What a row update needs.
#[derive(Clone, Copy)]
pub(super) struct Ctx<'a> {
    /// The blocked mask.
    pub blocked: &'a super::Mask,
    /// Metres per cell.
    pub resolution: f64,
    pub w: usize,
    pub h: usize,
    pub goal: (usize, usize),
    pub p_main: f64,
    pub p_slip: f64,
    pub gamma: f64,
}

#[inline(always)]
fn far(x: f32) -> f64 {
    // A move that does not bring the robot closer pays 3, or -1000 into a blocked cell.
    (x as f64).min(3.0)
}

/// One cell, any position (edges: a move off the map stays), as `Kernel::backup`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn cell(
    x: &Ctx<'_>,
    r: usize,
    c: usize,
    north: Option<&[f64]>,
    cur: &[f64],
    south: Option<&[f64]>,
    cln: &[f32],
    clc: &[f32],
    cls: &[f32],
) -> f64 {
    let (gc, gr) = x.goal;
    let (pm, ps, g) = (x.p_main, x.p_slip, x.gamma);
    let vc = cur[c];
    let (vn, rn) = match north {
        Some(n) => (n[c], if r < gr { cln[c] as f64 } else { far(cln[c]) }),
        None => (vc, far(clc[c])),
    };
    let (vs, rs) = match south {
        Some(s) => (s[c], if r > gr { cls[c] as f64 } else { far(cls[c]) }),
        None => (vc, far(clc[c])),
    };
    let (vw, rw) = if c > 0 {
        (
            cur[c - 1],
            if c > gc {
                clc[c - 1] as f64
            } else {
                far(clc[c - 1])
            },
        )
    } else {
        (vc, far(clc[c]))
    };
    let (ve, re) = if c + 1 < x.w {
        (
            cur[c + 1],
            if c < gc {
                clc[c + 1] as f64
            } else {
                far(clc[c + 1])
            },
        )
    } else {
        (vc, far(clc[c]))
    };
    let qn = rn + (pm * vn + ps * (vw + ve));
    let qs = rs + (pm * vs + ps * (vw + ve));
    let qw = rw + (pm * vw + ps * (vn + vs));
    let qe = re + (pm * ve + ps * (vn + vs));
    g * qn.max(qs).max(qw).max(qe)
}

/// Interior segment `[c0, c1)` of an interior row, the closer directions fixed, scalar.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn segment_scalar<const UP: bool, const DOWN: bool, const LEFT: bool, const RIGHT: bool>(
    x: &Ctx<'_>,
    rows: &Rows<'_>,
    out: &mut [f64],
    c0: usize,
    c1: usize,
    lo: &mut f64,
    hi: &mut f64,
) {
    let (pm, ps, g) = (x.p_main, x.p_slip, x.gamma);
    let (n, cur, s) = (rows.north, rows.cur, rows.south);
    let (cn, cc, cs) = (rows.cln, rows.clc, rows.cls);
    for c in c0..c1 {
        let rn = if UP { cn[c] as f64 } else { far(cn[c]) };
        let rs = if DOWN { cs[c] as f64 } else { far(cs[c]) };
        let rw = if LEFT {
            cc[c - 1] as f64
        } else {
            far(cc[c - 1])
        };
        let re = if RIGHT {
            cc[c + 1] as f64
        } else {
            far(cc[c + 1])
        };
        let (vn, vs, vw, ve) = (n[c], s[c], cur[c - 1], cur[c + 1]);
        let qn = rn + (pm * vn + ps * (vw + ve));
        let qs = rs + (pm * vs + ps * (vw + ve));
        let qw = rw + (pm * vw + ps * (vn + vs));
        let qe = re + (pm * ve + ps * (vn + vs));
        let nv = g * qn.max(qs).max(qw).max(qe);
        let d = nv - cur[c];
        *lo = lo.min(d);
        *hi = hi.max(d);
        out[c] = nv;
    }
}

/// The same segment with AVX-512, eight cells at a time (the scalar operations in the same
/// order).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
unsafe fn segment_avx512<const UP: bool, const DOWN: bool, const LEFT: bool, const RIGHT: bool>(
    x: &Ctx<'_>,
    rows: &Rows<'_>,
    out: &mut [f64],
    c0: usize,
    c1: usize,
    lo: &mut f64,
    hi: &mut f64,
) {
    use std::arch::x86_64::*;
    if c1 <= c0 {
        return;
    }
    let w = x.w;
    // Interior: columns c0-1 .. c1 exist in every row slice.
    assert!(c0 >= 1 && c1 < w);
    assert!(rows.north.len() >= w && rows.cur.len() >= w && rows.south.len() >= w);
    assert!(rows.cln.len() >= w && rows.clc.len() >= w && rows.cls.len() >= w && out.len() >= w);
    let n = c1 - c0;
    let full = n - n % 8;
    let pm = _mm512_set1_pd(x.p_main);
    let ps = _mm512_set1_pd(x.p_slip);
    let g = _mm512_set1_pd(x.gamma);
    let three = _mm512_set1_pd(3.0);
    let mut l = _mm512_set1_pd(f64::INFINITY);
    let mut h = _mm512_set1_pd(f64::NEG_INFINITY);
    let (np, cp, sp) = (rows.north.as_ptr(), rows.cur.as_ptr(), rows.south.as_ptr());
    let (cnp, ccp, csp) = (rows.cln.as_ptr(), rows.clc.as_ptr(), rows.cls.as_ptr());
    let op = out.as_mut_ptr();
    let mut k = 0;
    while k < full {
        let c = c0 + k;
        // SAFETY: c - 1 .. c + 9 <= c1 + 1 <= w: inside every slice (asserted above).
        unsafe {
            let ld = |p: *const f64| _mm512_loadu_pd(p);
            let lc = |p: *const f32| _mm512_cvtps_pd(_mm256_loadu_ps(p));
            let vn = ld(np.add(c));
            let vs = ld(sp.add(c));
            let vw = ld(cp.add(c - 1));
            let ve = ld(cp.add(c + 1));
            let vc = ld(cp.add(c));
            let rn = if UP {
                lc(cnp.add(c))
            } else {
                _mm512_min_pd(lc(cnp.add(c)), three)
            };
            let rs = if DOWN {
                lc(csp.add(c))
            } else {
                _mm512_min_pd(lc(csp.add(c)), three)
            };
            let rw = if LEFT {
                lc(ccp.add(c - 1))
            } else {
                _mm512_min_pd(lc(ccp.add(c - 1)), three)
            };
            let re = if RIGHT {
                lc(ccp.add(c + 1))
            } else {
                _mm512_min_pd(lc(ccp.add(c + 1)), three)
            };
            let we = _mm512_mul_pd(ps, _mm512_add_pd(vw, ve));
            let ns = _mm512_mul_pd(ps, _mm512_add_pd(vn, vs));
            let qn = _mm512_add_pd(rn, _mm512_add_pd(_mm512_mul_pd(pm, vn), we));
            let qs = _mm512_add_pd(rs, _mm512_add_pd(_mm512_mul_pd(pm, vs), we));
            let qw = _mm512_add_pd(rw, _mm512_add_pd(_mm512_mul_pd(pm, vw), ns));
            let qe = _mm512_add_pd(re, _mm512_add_pd(_mm512_mul_pd(pm, ve), ns));
            let q = _mm512_max_pd(_mm512_max_pd(_mm512_max_pd(qn, qs), qw), qe);
            let nv = _mm512_mul_pd(g, q);
            let d = _mm512_sub_pd(nv, vc);
            l = _mm512_min_pd(l, d);
            h = _mm512_max_pd(h, d);
            _mm512_storeu_pd(op.add(c), nv);
        }
        k += 8;
    }
    let mut la = [0.0f64; 8];
    let mut ha = [0.0f64; 8];
    // SAFETY: eight f64 each.
    unsafe {
        _mm512_storeu_pd(la.as_mut_ptr(), l);
        _mm512_storeu_pd(ha.as_mut_ptr(), h);
    }
    for j in 0..8 {
        *lo = lo.min(la[j]);
        *hi = hi.max(ha[j]);
    }
    segment_scalar::<UP, DOWN, LEFT, RIGHT>(x, rows, out, c0 + full, c1, lo, hi);
}

/// The three input rows of an interior row and their payoff rows.
struct Rows<'a> {
    north: &'a [f64],
    cur: &'a [f64],
    south: &'a [f64],
    cln: &'a [f32],
    clc: &'a [f32],
    cls: &'a [f32],
}

/// Which kernel the interior uses.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Simd {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Simd {
    /// The best the CPU has.
    pub(super) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Simd::Avx512;
            }
        }
        Simd::Scalar
    }
}

macro_rules! segments {
    ($seg:ident, $x:expr, $rows:expr, $out:expr, $r:expr, $lo:expr, $hi:expr) => {{
        let x = $x;
        let (gc, gr) = x.goal;
        let w = x.w;
        let r = $r;
        let (up, down) = (r < gr, r > gr);
        let a = gc.clamp(1, w - 1);
        let b = (gc + 1).clamp(1, w - 1);
        macro_rules! seg {
            ($l:expr, $rr:expr, $c0:expr, $c1:expr) => {
                match (up, down) {
                    (true, _) => $seg::<true, false, $l, $rr>(x, $rows, $out, $c0, $c1, $lo, $hi),
                    (_, true) => $seg::<false, true, $l, $rr>(x, $rows, $out, $c0, $c1, $lo, $hi),
                    _ => $seg::<false, false, $l, $rr>(x, $rows, $out, $c0, $c1, $lo, $hi),
                }
            };
        }
        seg!(false, true, 1, a);
        if r != gr {
            seg!(false, false, a, b);
        }
        seg!(true, false, b, w - 1);
    }};
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn interior_avx512(
    x: &Ctx<'_>,
    rows: &Rows<'_>,
    out: &mut [f64],
    r: usize,
    lo: &mut f64,
    hi: &mut f64,
) {
    // SAFETY: the CPU has AVX-512F (the caller checked).
    unsafe { segments!(segment_avx512, x, rows, out, r, lo, hi) }
}

fn interior_scalar(
    x: &Ctx<'_>,
    rows: &Rows<'_>,
    out: &mut [f64],
    r: usize,
    lo: &mut f64,
    hi: &mut f64,
) {
    segments!(segment_scalar, x, rows, out, r, lo, hi)
}

/// The paper payoff of a closer move into every cell of row `r` (as
/// `GridMdp::closer_payoff`, the same expression, so the same bits).
pub(super) fn payoff_row(x: &Ctx<'_>, r: usize, out: &mut [f32]) {
    let w = x.w;
    let (gc, gr) = x.goal;
    let dr2 = (r as f64 - gr as f64).powi(2);
    for (c, o) in out[..w].iter_mut().enumerate() {
        let b = x.blocked.get(r * w + c);
        let d = (((c as f64 - gc as f64).powi(2) + dr2).sqrt()) * x.resolution;
        let p = (super::problem::PAPER_STEP_PAYOFF + 1000.0 / (d + 2.0)) as f32;
        *o = if b {
            super::problem::PAPER_OBSTACLE_PAYOFF as f32
        } else {
            p
        };
    }
}

/// The payoff rows `r + 1`, `r`, `r - 1` (the row itself off the map).
pub(super) struct PayRows<'a> {
    pub north: &'a [f32],
    pub cur: &'a [f32],
    pub south: &'a [f32],
}

/// One Jacobi sweep of row `r` (`cur`, with rows `r + 1` = `north` and `r - 1` = `south` of
/// the same sweep, `None` off the map) into `out`; min and max of the change into `lo`, `hi`.
/// The goal keeps its value.
#[allow(clippy::too_many_arguments)]
pub(super) fn row(
    x: &Ctx<'_>,
    simd: Simd,
    r: usize,
    north: Option<&[f64]>,
    cur: &[f64],
    south: Option<&[f64]>,
    pay: &PayRows<'_>,
    out: &mut [f64],
    lo: &mut f64,
    hi: &mut f64,
) {
    let w = x.w;
    let (cln, clc, cls) = (pay.north, pay.cur, pay.south);
    let (gc, gr) = x.goal;
    let interior = w >= 3 && north.is_some() && south.is_some();
    let mut edge = |c: usize, lo: &mut f64, hi: &mut f64| {
        if r == gr && c == gc {
            out[c] = cur[c];
            return;
        }
        let nv = cell(x, r, c, north, cur, south, cln, clc, cls);
        let d = nv - cur[c];
        *lo = lo.min(d);
        *hi = hi.max(d);
        out[c] = nv;
    };
    if !interior {
        for c in 0..w {
            edge(c, lo, hi);
        }
        return;
    }
    edge(0, lo, hi);
    edge(w - 1, lo, hi);
    let rows = Rows {
        north: north.expect("interior"),
        cur,
        south: south.expect("interior"),
        cln,
        clc,
        cls,
    };
    if r == gr && (1..w - 1).contains(&gc) {
        out[gc] = cur[gc];
    }
    match simd {
        Simd::Scalar => interior_scalar(x, &rows, out, r, lo, hi),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `Simd::Avx512` is only chosen when the CPU has it.
        Simd::Avx512 => unsafe { interior_avx512(x, &rows, out, r, lo, hi) },
    }
}

/// Rows `[s0, s1)` of `sweeps` Jacobi sweeps from `a` (the whole grid, read only) into `b`
/// (those rows only: `b[0..w]` is row `s0`), recomputing the rows of the other side that later sweeps need;
/// returns each sweep's min and max change over rows `[s0, s1)`. `ring` is scratch of at least
/// `3 * w * (sweeps - 1)` values.
// The kernel's inputs are all distinct slices and counters of one tile; a struct would only
// rename them.
#[allow(clippy::too_many_arguments)]
pub(super) fn slab(
    x: &Ctx<'_>,
    simd: Simd,
    a: &[f64],
    b: &mut [f64],
    s0: usize,
    s1: usize,
    sweeps: usize,
    ring: &mut [f64],
) -> Vec<(f64, f64)> {
    let (w, h) = (x.w, x.h);
    let t_max = sweeps;
    let mut span = vec![(f64::INFINITY, f64::NEG_INFINITY); t_max];
    // Rows of sweep t (1-based): [lo_t, hi_t).
    let range = |t: usize| {
        let extra = t_max - t;
        (s0.saturating_sub(extra), (s1 + extra).min(h))
    };
    let (first, _) = range(1);
    let (_, last_end) = range(t_max);
    let (_, first_end) = range(1);
    // Payoff rows, computed once per pass: row j + 1 at iteration j, kept while a sweep may
    // read it (rows j - t_max .. j + 1 at iteration j).
    let slots = t_max + 3;
    let mut pring = vec![0.0f32; slots * w];
    let fill = |pring: &mut [f32], r: usize| {
        let o = (r % slots) * w;
        payoff_row(x, r, &mut pring[o..o + w]);
    };
    for r in first.saturating_sub(1)..(first + 1).min(h) {
        fill(&mut pring, r);
    }
    // Iteration j: sweep t computes row j - (t - 1).
    let j_end = last_end + t_max - 1;
    for j in first..j_end {
        if j + 1 < first_end.saturating_add(1).min(h) {
            fill(&mut pring, j + 1);
        }
        for t in 1..=t_max {
            let Some(r) = j.checked_sub(t - 1) else {
                continue;
            };
            let (rl, rh) = range(t);
            if r < rl || r >= rh {
                continue;
            }
            let own = r >= s0 && r < s1;
            let prow = |rr: usize| &pring[(rr % slots) * w..(rr % slots) * w + w];
            let pay = PayRows {
                north: prow(if r + 1 < h { r + 1 } else { r }),
                cur: prow(r),
                south: prow(if r > 0 { r - 1 } else { r }),
            };
            let (mut lo, mut hi) = span[t - 1];
            let (mut dlo, mut dhi) = (f64::INFINITY, f64::NEG_INFINITY);
            let (lo_ref, hi_ref) = if own {
                (&mut lo, &mut hi)
            } else {
                (&mut dlo, &mut dhi)
            };
            if t == 1 {
                let north = (r + 1 < h).then(|| &a[(r + 1) * w..(r + 2) * w]);
                let south = (r > 0).then(|| &a[(r - 1) * w..r * w]);
                let cur = &a[r * w..(r + 1) * w];
                let o = (r % 3) * w;
                let out = if t_max == 1 {
                    &mut b[(r - s0) * w..(r - s0 + 1) * w]
                } else {
                    &mut ring[o..o + w]
                };
                row(x, simd, r, north, cur, south, &pay, out, lo_ref, hi_ref);
            } else {
                // Inputs: sweep t - 1's rows r - 1, r, r + 1 in its ring; output: sweep t's
                // ring, or `b` for the last sweep.
                let (inp, outp) = ring.split_at_mut((t - 1) * 3 * w);
                let base = (t - 2) * 3 * w;
                let get = |rr: usize| {
                    let o = base + (rr % 3) * w;
                    &inp[o..o + w]
                };
                let north = (r + 1 < h).then(|| get(r + 1));
                let south = (r > 0).then(|| get(r - 1));
                let cur = get(r);
                let o = (r % 3) * w;
                let out = if t == t_max {
                    &mut b[(r - s0) * w..(r - s0 + 1) * w]
                } else {
                    &mut outp[o..o + w]
                };
                row(x, simd, r, north, cur, south, &pay, out, lo_ref, hi_ref);
            }
            span[t - 1] = (lo, hi);
        }
    }
    span
}

/// `sweeps` Jacobi sweeps from `a` into `b`, on one or two threads (`ring`: one scratch per
/// thread); returns each sweep's min and max change over the whole grid.
pub(super) fn pass(
    x: &Ctx<'_>,
    simd: Simd,
    a: &[f64],
    b: &mut [f64],
    sweeps: usize,
    rings: &mut [Vec<f64>],
) -> Vec<(f64, f64)> {
    let (w, h) = (x.w, x.h);
    let need = 3 * w * (sweeps.max(1) - 1);
    for r in rings.iter_mut() {
        if r.len() < need {
            r.resize(need, 0.0);
        }
    }
    if rings.len() < 2 || h < 2 {
        return slab(x, simd, a, b, 0, h, sweeps, &mut rings[0]);
    }
    let m = h / 2;
    let (b0, b1) = b.split_at_mut(m * w);
    let (r0, r1) = rings.split_at_mut(1);
    let (s0, s1) = rayon::join(
        || slab(x, simd, a, b0, 0, m, sweeps, &mut r0[0]),
        || slab(x, simd, a, b1, m, h, sweeps, &mut r1[0]),
    );
    s0.iter()
        .zip(&s1)
        .map(|(p, q)| (p.0.min(q.0), p.1.max(q.1)))
        .collect()
}
