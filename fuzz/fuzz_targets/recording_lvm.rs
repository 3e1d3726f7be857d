//! Fuzz target `recording_lvm`: `slipsense_fuzz::Kind::RecordingLvm` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(RecordingLvm);
