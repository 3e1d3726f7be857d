//! Fuzz target `samples_parquet`: `slipsense_fuzz::Kind::SamplesParquet` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(SamplesParquet);
