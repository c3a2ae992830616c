//! The measurement of a contact zone, shared by images, simulations and
//! renders (docs/design.md, "Measuring a contact zone"; paper, Methods
//! "Imaging of the interfacial shape"): the fit frame, the bounded sine fit
//! under the paper's wavelength rules, the amplitude range and sagitta, the
//! shape class, and the contacts of exactly known contours. It depends on
//! nothing else in the crate, so every producer of contact zones measures
//! them the same way.

pub(crate) mod contact_zone;
pub mod contour_contacts;
pub(crate) mod frame;
pub mod reduced_area;
pub(crate) mod shape_class;
pub(crate) mod sine_fit;
pub(crate) mod trig;

pub(crate) use contact_zone::{measure_contact_zone, ContactZone, MeasureError, MeasureSettings};
pub use frame::{FitFrame, Frame};
pub use shape_class::{classify, ClassifyRules, ShapeClass};
