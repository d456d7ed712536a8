# protocol/bench — codec benchmarks (filled in next).
