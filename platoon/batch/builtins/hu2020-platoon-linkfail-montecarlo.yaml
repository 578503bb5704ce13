# Monte-Carlo over link failures and packet loss (thesis Ch. 6, Sec. 6.4) on SUMO: the
# predecessor-following (PF) and two-predecessor-following (TPF) platoons over sampled V2V (the
# platoon-v2v-pf built-in: 10 Hz beacons, 50 ms delay, extrapolated), with 0 to 3 links drawn at
# random failing for good at random times while the leader accelerates (8-20 s), and 0 to 30 %
# Bernoulli packet loss, 20 seeds per point. Each seed draws the failing links, their times and the
# lost packets. On PF every failure cuts a follower off its leader, so the fallback ACC takes over;
# on TPF a follower keeps a path through its other predecessor unless both of its links fail.
# summary.csv reports per point the fraction that settles (settled_fraction), the fraction unsafe
# (unsafe_fraction) and the worst spacing error (max_abs_spacing_error_m_max).
title: "Sec. 6.4 Monte-Carlo: PF and TPF, 0-3 random link failures, 0-30 % V2V packet loss, 20 seeds each"
name: hu2020-platoon-linkfail-montecarlo
base: platoon-v2v-pf
set:
  topology.random_failures: {count: 0, window: [8.0, 20.0]}
grid:
  topology.preset: [pf, tpf]
  topology.random_failures.count: [0, 1, 2, 3]
  communication.loss.p: [0.0, 0.1, 0.2, 0.3]
seeds: 20
metrics:
  - settling_time_s
  - max_abs_spacing_error_m
  - final_max_abs_spacing_error_m
  - min_gap_m
  - collisions
  - loss_ratio
  - spanning_tree_lost_s
