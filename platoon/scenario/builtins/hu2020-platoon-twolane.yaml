# Sec. 6.5, the hardware experiment as a scenario: two lanes, three vehicles
# each, every lane its own platoon. In each lane the first follower hears its
# leader and the two followers hear each other (bidirectional, Fig. 6.6).
# Both leaders start from rest side by side; ideal communication.
# The robots' parameters are not printed: the vehicles are Table 6.1's.
name: hu2020-platoon-twolane
title: "Thesis Sec. 6.5 as a scenario: two lanes, two three-vehicle platoons from rest, bidirectional followers"
backend: sumo
duration: 45.0
vehicles:
  - {id: a0, platoon: lane1, lane: 0, mass: 1753, tau: 0.51}
  - {id: a1, platoon: lane1, lane: 0, mass: 1837, tau: 0.55}
  - {id: a2, platoon: lane1, lane: 0, mass: 1942, tau: 0.62}
  - {id: b0, platoon: lane2, lane: 1, mass: 1764, tau: 0.52}
  - {id: b1, platoon: lane2, lane: 1, mass: 1029, tau: 0.33}
  - {id: b2, platoon: lane2, lane: 1, mass: 1688, tau: 0.48}
initial:
  leader: {position: 50.0, speed: 0.0, acceleration: 0.0}   # both leaders, side by side
  followers: desired
  xi: 0.0
# The leaders accelerate at 0.8 m/s^2 for 10 s, then cruise at 8 m/s.
leader_input: {kind: piecewise_constant, times: [0.5, 10.5], values: [0.0, 0.8, 0.0]}
spacing: {policy: constant, d_r: 5.0}
topology:
  # per platoon: leader -> follower 1 <-> follower 2
  preset: bd
controller: {gamma: 100.0, phi: 10.0}
integrator: {method: rk4, step: 0.002, record_interval: 0.1}
sumo: {network: highway, route: main, step_length: 0.1}
communication: {mode: ideal}
