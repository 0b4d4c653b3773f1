//! `spmhd study accuracy-cost`: error against wall time (filled in by the sweep below).
use super::StudyOptions;

pub struct AccuracyCostSummary {
    pub report: Option<std::path::PathBuf>,
    pub lines: Vec<String>,
}

pub fn run(_opt: &StudyOptions) -> Result<AccuracyCostSummary, String> {
    Err("not written yet".into())
}
