//! The image side: reading pixels into contact zones (segmentation, thinning,
//! skeleton graph, cells and interfaces), and the measurement of contact
//! zones shared with the simulator (fit frame, bounded sine fit, shape classifier).

pub mod aggregate;
pub mod batch;
pub mod components;
pub mod contact_end;
pub mod contact_zone;
pub mod contour_contacts;
pub mod enhance;
pub mod focus;
pub mod frame;
pub mod grid_search;
pub mod mask_clean;
pub mod membrane_channel;
pub mod pipeline;
pub mod raster;
pub mod selection;
pub mod shape_class;
pub mod sine_fit;
pub mod skeleton;
pub mod skeleton_graph;
pub mod stretch;
pub mod subpixel;
pub mod threshold;
pub mod trig;
pub mod valley_cut;

pub use contact_zone::{
    measure_contact_zone, ContactZone, FitQuality, MeasureError, MeasureSettings,
};
pub use frame::{FitFrame, Frame};
pub use pipeline::{analyze_page, AggregateResult, AnalyzeSettings, InterfaceResult, PageAnalysis};
pub use raster::{Gray, Mask};
pub use shape_class::{classify, ClassifyRules, ShapeClass};
