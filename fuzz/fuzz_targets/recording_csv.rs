//! Fuzz target `recording_csv`: `slipsense_fuzz::Kind::RecordingCsv` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(RecordingCsv);
