//! Fuzz target `model`: `slipsense_fuzz::Kind::Model` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(Model);
