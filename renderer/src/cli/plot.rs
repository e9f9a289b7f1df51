//! `microscatter plot`.

use clap::Args;

use super::CliResult;

#[derive(Args)]
pub struct PlotArgs {}

pub fn run(_args: PlotArgs) -> CliResult {
    Err("not yet".into())
}
