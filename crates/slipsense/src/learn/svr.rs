//! (svr: to be written)
