# Seven vehicles on two-predecessor following at 23 m/s, 1,500 veh/h beside them. Both links into
# v4 fail at random (seeded): v4 is cut off from the leader from 27.35 s to 33.6 s, it and the two
# behind it fall back to the ACC, and the loose join bounds hand them back to the cooperative law
# with errors of metres. Their coupling weights wind up (Eq. (6.6)) until, near 39.8 s, v5's
# xi = -192 puts its fastest pole beyond what RK4's 2 ms on-board step can follow.
# Written for the test of the step that follows the state.
name: random-failure-rejoin
title: "Seven vehicles, a follower cut off at random for 6 s and handed back with a large error"
backend: sumo
duration: 45.0
vehicles:
  - {id: v0, mass: 1753, tau: 0.51}
  - {id: v1, mass: 1837, tau: 0.55}
  - {id: v2, mass: 1942, tau: 0.62}
  - {id: v3, mass: 1764, tau: 0.52}
  - {id: v4, mass: 1029, tau: 0.33}
  - {id: v5, mass: 1688, tau: 0.48}
  - {id: v6, mass: 1500, tau: 0.45}
initial:
  leader: {position: 400.0, speed: 23.0}
leader_input: {kind: piecewise_constant, times: [10.0, 12.0], values: [0.0, 1.0, 0.0]}
spacing: {policy: constant, d_r: 8.0}
topology:
  preset: tpf
  random_failures:
    rate: 0.05
    mean_outage: 6.0
    seed: 251
    links: [{from: v2, to: v4}, {from: v3, to: v4}]
fallback: {join_error: 10.0, join_speed: 10.0, join_accel: 100.0}
integrator: {method: rk4, step: 0.002, record_interval: 0.1}
sumo:
  network: highway
  background: [{lane: 1, vehs_per_hour: 1500}]
