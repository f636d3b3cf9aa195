//! depth_render
