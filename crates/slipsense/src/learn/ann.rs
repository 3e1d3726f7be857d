//! (ann: to be written)
