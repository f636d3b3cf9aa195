//! Garment categories: the classes of the recogniser's first layer.
//!
//! A module of its own, beneath [`crate::garment`] and [`crate::material`]: the garment
//! carries its category and the material presets are chosen per category, so both import
//! it from here rather than from each other. Re-exported as `cloth_sim::Category` and
//! `cloth_sim::garment::Category`.

use serde::{Deserialize, Serialize};

/// Garment category (the first layer's classes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    Sweater,
    Jeans,
    Shorts,
    Tshirt,
    Towel,
}

impl Category {
    pub const ALL: [Category; 5] = [
        Category::Sweater,
        Category::Jeans,
        Category::Shorts,
        Category::Tshirt,
        Category::Towel,
    ];

    /// Lower-case name, as in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Category::Sweater => "sweater",
            Category::Jeans => "jeans",
            Category::Shorts => "shorts",
            Category::Tshirt => "tshirt",
            Category::Towel => "towel",
        }
    }

    /// Parses a category name (`t-shirt` is accepted for `tshirt`).
    pub fn from_name(name: &str) -> Option<Category> {
        let n = name.to_ascii_lowercase();
        Category::ALL
            .into_iter()
            .find(|c| c.name() == n || (n == "t-shirt" && *c == Category::Tshirt))
    }
}
