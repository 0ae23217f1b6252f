namespace exc::sim {}  // namespace exc::sim
