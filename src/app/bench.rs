//! `gridmap bench`: to be written.
use super::args::BenchArgs;
use super::AppError;

pub fn bench_command(_args: &BenchArgs) -> Result<(), AppError> {
    Err(AppError::Failed("bench: not yet".into()))
}
