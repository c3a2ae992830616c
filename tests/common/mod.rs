pub mod draw;
pub mod tiff_fixture;
