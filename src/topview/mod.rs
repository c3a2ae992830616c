//! Top views of sedimented cells → the microscopic aggregation index
//! (`rouleau mai`; paper, "Microscopic aggregation index").

pub mod batch;
pub(crate) mod clusters;
pub(crate) mod contacts;
pub mod criterion;
pub mod field;
pub mod groups;
pub(crate) mod mai;
pub(crate) mod prepare;
pub(crate) mod ridge;
pub mod segment;
pub mod settings;
pub(crate) mod watershed;
