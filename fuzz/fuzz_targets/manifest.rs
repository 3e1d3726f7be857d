//! Fuzz target `manifest`: `slipsense_fuzz::Kind::Manifest` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(Manifest);
