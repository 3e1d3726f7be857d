//! Fuzz target `recording_parquet`: `slipsense_fuzz::Kind::RecordingParquet` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(RecordingParquet);
