//! Top views of sedimented cells → the microscopic aggregation index
//! (`rouleau mai`; paper, "Microscopic aggregation index").

pub mod batch;
pub mod clusters;
pub mod contacts;
pub mod criterion;
pub mod field;
pub mod groups;
pub mod mai;
pub mod prepare;
pub mod ridge;
pub mod segment;
pub mod settings;
pub mod watershed;
