//! (scale: to be written)
