//! Subcommands of the `microscatter` program, one file each.

pub mod advise;
pub mod advisor_charts;
pub mod bench;
pub mod brdf;
pub mod demo;
pub mod diff;
pub mod medium;
pub mod microgeometry;
pub mod mie;
pub mod plot;
pub mod render;
pub mod render_charts;

/// Errors of the command-line program: a message for the user, already naming the
/// file, field and value involved.
pub type CliResult = Result<(), String>;
