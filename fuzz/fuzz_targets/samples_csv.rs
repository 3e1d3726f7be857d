//! Fuzz target `samples_csv`: `slipsense_fuzz::Kind::SamplesCsv` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(SamplesCsv);
