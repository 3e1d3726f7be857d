//! Fuzz target `channel_map`: `slipsense_fuzz::Kind::ChannelMap` (the input kind, its entry point and bound).
#![no_main]
slipsense_fuzz::target!(ChannelMap);
