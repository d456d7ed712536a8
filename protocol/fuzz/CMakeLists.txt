# protocol/fuzz — libFuzzer targets (filled in next).
