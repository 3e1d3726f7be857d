//! (gbm: to be written)
