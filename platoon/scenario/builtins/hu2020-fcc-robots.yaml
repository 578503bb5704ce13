# Sec. 4.4.2: the formation-containment experiment with six Mona robots, as a
# scenario. Unicycles linearised to double integrators [x, v_x, y, v_y]
# (Sec. 3.4.1), starting at rest. Fig. 4.8 was lost; this graph meets
# Assumptions 4.2.2, 4.3.1 and 4.3.2 (ERRATA): leaders r3..r6 in a directed ring,
# r3 pinned to the target; follower r1 hears r3 and r5, r2 hears r4, r6 and r1.
# K1 = -w^2 on the positions makes the rotating square feasible, condition
# (4.18); with the target's input zero, the target itself swings as
# x'' = -w^2 x from [0.7, 0, 0.7, 0]. Q, R, mu, eta and the robots' speed limit
# are not printed: they are documented choices here.
kind: containment
name: hu2020-fcc-robots
title: "Thesis Sec. 4.4.2: four unicycle leaders in a rotating square, two followers inside, from rest"
duration: 80.0
dynamics:
  A: [[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
  B: [[0, 0], [1, 0], [0, 0], [0, 1]]
  K1: [[-0.01, 0, 0, 0], [0, 0, -0.01, 0]]
agents: unicycle
unicycle: {v_max: 0.5, v_eps: 0.02}
design:
  Q: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
  R: [[1, 0], [0, 1]]
  mu: 0.02
  eta: 0.02
  sigma: 0.0
  boundary_layer: 0.01
  c0: 0.0
virtual_leader: target
virtual_leader_state: [0.7, 0.0, 0.7, 0.0]
leaders: [r3, r4, r5, r6]
followers: [r1, r2]
links:
  - {from: target, to: r3}
  - {from: r6, to: r3}
  - {from: r3, to: r4}
  - {from: r4, to: r5}
  - {from: r5, to: r6}
  - {from: r3, to: r1}
  - {from: r5, to: r1}
  - {from: r4, to: r2}
  - {from: r6, to: r2}
  - {from: r1, to: r2}
# h_i = [r sin(wt + 2(i-3)pi/4), w r cos(.), r cos(.), -w r sin(.)], r = 0.3 m, w = 0.1 rad/s
formation:
  kind: ring
  amplitudes: [0.3, 0.03, 0.3, 0.03]
  omega: 0.1
  phase0: 0.0
  offsets: [0.0, 1.5707963267948966, 1.5707963267948966, 3.141592653589793]
initial:
  mode: given
  states:
    r3: [0.2, 0.0, 0.2, 0.0]
    r4: [1.0, 0.0, 0.2, 0.0]
    r5: [1.0, 0.0, 1.0, 0.0]
    r6: [0.2, 0.0, 1.0, 0.0]
    r1: [0.5, 0.0, 0.3, 0.0]
    r2: [0.8, 0.0, 0.7, 0.0]
integrator: {method: LSODA, record_interval: 0.1, rtol: 1.0e-7, atol: 1.0e-9}
metrics: {hull_tol: 1.0e-3, hull_coords: [0, 2], settle_tol: 0.05}
