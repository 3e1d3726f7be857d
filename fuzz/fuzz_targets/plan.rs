//! Fuzz target `plan`: `slipsense_fuzz::Kind::Plan` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(Plan);
