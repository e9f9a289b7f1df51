//! `microscatter demo`.

use clap::Args;

use super::CliResult;

#[derive(Args)]
pub struct DemoArgs {}

pub fn run(_args: DemoArgs) -> CliResult {
    Err("not yet".into())
}
