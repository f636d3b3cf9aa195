//! sparse_code
