# Sec. 4.4.1: formation-containment of twelve networked satellites. Fig. 4.2 was
# lost; this graph meets Assumptions 4.2.2, 4.3.1 and 4.3.2 (ERRATA): the six
# leaders s7..s12 form a directed ring, s7 pinned to the virtual leader vl; each
# follower hears one or two leaders and its predecessor (f1 hears two leaders).
# 0-1 weights. The virtual leader's input is zero (sigma = 0).
kind: containment
name: hu2020-fcc-satellites
title: "Thesis Sec. 4.4.1: six satellites in a rotating hexagon, six followers contained in it"
duration: 40.0
dynamics:
  A: [[0, 1, 0], [0, 0, 1], [-4, -1, -4]]
  B: [[0, 1], [0, -1], [1, 0]]
  K1: [[0, 0, 0], [0, 0, 0]]
design:
  Q: [[0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05]]
  R: [[1, 0], [0, 1]]
  mu: 0.2
  eta: 0.2
  sigma: 0.0
  boundary_layer: 0.01
  c0: 0.0
virtual_leader: vl
virtual_leader_state: [0.0, 0.0, 0.0]
leaders: [s7, s8, s9, s10, s11, s12]
followers: [f1, f2, f3, f4, f5, f6]
links:
  - {from: vl, to: s7}
  - {from: s12, to: s7}
  - {from: s7, to: s8}
  - {from: s8, to: s9}
  - {from: s9, to: s10}
  - {from: s10, to: s11}
  - {from: s11, to: s12}
  - {from: s7, to: f1}
  - {from: s8, to: f1}
  - {from: s9, to: f2}
  - {from: f1, to: f2}
  - {from: s10, to: f3}
  - {from: s11, to: f3}
  - {from: f2, to: f3}
  - {from: s12, to: f4}
  - {from: f3, to: f4}
  - {from: s7, to: f5}
  - {from: s9, to: f5}
  - {from: f4, to: f5}
  - {from: s11, to: f6}
  - {from: f5, to: f6}
# h_i = [15 sin(t + (i-7) pi/3), 15 cos(t + (i-7) pi/3), -15 sin(t + (i-7) pi/3)], i = 7..12
formation:
  kind: ring
  amplitudes: [15.0, 15.0, 15.0]
  omega: 1.0
  phase0: 0.0
  offsets: [0.0, 1.5707963267948966, 3.141592653589793]
initial: {mode: uniform, low: -10.0, high: 10.0, seed: 2020}
integrator: {method: LSODA, record_interval: 0.1, rtol: 1.0e-7, atol: 1.0e-9}
metrics: {hull_tol: 1.0e-3, settle_tol: 0.05}
