pub mod mie;
pub mod plot;
