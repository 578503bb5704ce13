# The predecessor-following built-in over sampled V2V on SUMO: 10 Hz beacons,
# 20 % Bernoulli packet loss and 50 ms delay. Receivers hold the newest packet
# and extrapolate it by its age with the sender's speed and acceleration.
name: platoon-v2v-pf
title: "hu2020-platoon-pf over V2V on SUMO: 10 Hz beacons, 20 % loss, 50 ms delay"
backend: sumo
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
  # v_k hears v_(k-1): v0 -> v1 -> v2 -> v3 -> v4 -> v5
  preset: pf
controller: {gamma: 100.0, phi: 10.0}
integrator: {method: rk4, step: 0.002, record_interval: 0.1}
sumo: {network: highway, route: main, lane: 0, step_length: 0.1}
communication:
  mode: v2v
  beacon_period: 0.1
  delay: 0.05
  loss: {model: bernoulli, p: 0.2}
  extrapolate: true
  seed: 7
