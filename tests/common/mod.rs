pub mod draw;
pub mod formats;
pub mod tiff_fixture;
