//! Fitting a scan or point cloud: the start hypotheses from its principal axes, the whole fit's
//! schedule, and the harder clouds of the robustness benchmark.

pub mod harder;
pub(crate) mod init;
pub(crate) mod schedule;
