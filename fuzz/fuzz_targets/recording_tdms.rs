//! Fuzz target `recording_tdms`: `slipsense_fuzz::Kind::RecordingTdms` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(RecordingTdms);
