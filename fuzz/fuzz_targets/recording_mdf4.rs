//! Fuzz target `recording_mdf4`: `slipsense_fuzz::Kind::RecordingMdf4` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(RecordingMdf4);
