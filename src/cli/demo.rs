//! `rescue-sim demo`.
pub fn paper_demo(
    _out: &std::path::Path,
    _seed: Option<u64>,
    _t: Option<f64>,
    _quick: bool,
) -> anyhow::Result<()> {
    Ok(())
}
