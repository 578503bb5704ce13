# Sec. 6.4, Topology 2 (Fig. 6.3(b) was lost): two-predecessor following.
# Table 6.1's vehicles; drag parameters take the documented defaults (ERRATA).
# The followers start at their desired places (ERRATA), so every spacing error
# is zero until the leader's input w0 = 1 m/s^2 on 10 s <= t < 12 s, Eq. (6.20).
name: hu2020-platoon-tpf
title: "Thesis Sec. 6.4, Topology 2: two-predecessor following, six heterogeneous vehicles"
duration: 40.0
vehicles:
  - {id: v0, mass: 1753, tau: 0.51}
  - {id: v1, mass: 1837, tau: 0.55}
  - {id: v2, mass: 1942, tau: 0.62}
  - {id: v3, mass: 1764, tau: 0.52}
  - {id: v4, mass: 1029, tau: 0.33}
  - {id: v5, mass: 1688, tau: 0.48}
initial:
  leader: {position: 200.0, speed: 8.0, acceleration: 0.0}
  followers: desired
  xi: 0.0
leader_input: {kind: piecewise_constant, times: [10.0, 12.0], values: [0.0, 1.0, 0.0]}
spacing: {policy: constant, d_r: 5.0}
topology:
  # v_k hears v_(k-1) and v_(k-2); v1 hears only the leader, v2 hears v1 and the leader.
  preset: tpf
controller: {gamma: 100.0, phi: 10.0}
integrator: {method: rk4, step: 0.002, record_interval: 0.01}
