//! (rf: to be written)
