//! The jobs behind the commands, as library calls: [`analyze`] (images →
//! contact zones and their tables, overlays and design summary),
//! [`invert`] (measurements → adhesion energies and their tables and plot)
//! and [`run`] (both on one folder, the measurements handed over in
//! memory); [`evaluate`] scores the image side against rendered truth. Each takes a documented job description and a
//! [`Progress`](crate::progress::Progress) reporter; the command line only
//! turns its arguments into the description and prints what comes back.

pub mod analyze;
pub mod evaluate;
pub mod invert;
pub mod posterior;
pub mod run;
mod validate;
