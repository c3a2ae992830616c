//! The image side's measurement of contact zones, shared with the simulator:
//! fit frame, bounded sine fit, shape classifier.

pub mod contact_zone;
pub mod contour_contacts;
pub mod frame;
pub mod shape_class;
pub mod sine_fit;

pub use contact_zone::{
    measure_contact_zone, ContactZone, FitQuality, MeasureError, MeasureSettings,
};
pub use frame::{FitFrame, Frame};
pub use shape_class::{classify, ClassifyRules, ShapeClass};
