//! (tree: to be written)
