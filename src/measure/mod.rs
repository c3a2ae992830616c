//! The measurement of a contact zone, shared by images, simulations and
//! renders (docs/design.md, "Measuring a contact zone"; paper, Methods
//! "Imaging of the interfacial shape"): the fit frame, the bounded sine fit
//! under the paper's wavelength rules, the amplitude range and sagitta, the
//! shape class, and the contacts of exactly known contours. It depends on
//! nothing else in the crate, so every producer of contact zones measures
//! them the same way.

pub mod contact_zone;
pub mod contour_contacts;
pub mod frame;
pub mod shape_class;
pub mod sine_fit;
pub mod trig;

pub use contact_zone::{
    measure_contact_zone, ContactZone, FitQuality, MeasureError, MeasureSettings,
};
pub use frame::{FitFrame, Frame};
pub use shape_class::{classify, ClassifyRules, ShapeClass};
