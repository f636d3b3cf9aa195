pub mod images;
pub mod vlfeat;
