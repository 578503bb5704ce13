# Sec. 3.4.2: multi-target surveillance by twelve unicycle robots (linearised to
# double integrators, Sec. 3.4.1). Until 60 s all twelve circle the four targets
# (r = 20 m, w = 0.1 rad/s); at 60 s the targets get the printed inputs for 1.5 s
# and the robots split into three subgroups: r1-r4 around t13 and t14 (r = 20 m,
# w = 0.1), r5-r8 around t15 (15 m, 0.2 rad/s), r9-r12 around t16 (10 m, 0.3 rad/s).
# Fig. 3.2 was lost: these graphs meet Assumptions 3.3.1-3.3.3 (ERRATA). Before
# 60 s r1 and r7 hear all four targets and every other robot hears the one before
# it; after 60 s each subgroup is a chain from its well-informed head, with no
# links between subgroups. The targets start in a 4 m square moving together at
# 0.5 m/s. The robots start at rest, spread over +-40 m. Note: the printed inputs
# have norms up to 2.06 while sigma = 0.5 and mu = 1 (as printed).
kind: tracking
name: hu2020-tgft-surveillance
title: 'Thesis Sec. 3.4.2: twelve robots encircle four targets, then split into three subgroups at 60 s'
duration: 100.0
dynamics:
  A:
  - [0, 1, 0, 0]
  - [0, 0, 0, 0]
  - [0, 0, 0, 1]
  - [0, 0, 0, 0]
  B:
  - [0, 0]
  - [1, 0]
  - [0, 0]
  - [0, 1]
agents: unicycle
unicycle: {v_max: 10.0, v_eps: 0.05}
design:
  Q:
  - [0.05, 0, 0, 0]
  - [0, 0.01, 0, 0]
  - [0, 0, 0.2, 0]
  - [0, 0, 0, 0.01]
  R:
  - [1, 0]
  - [0, 1]
  mu: 1.0
  sigma: 0.5
  boundary_layer: 0.01
  c0: 1.0
followers: &id001 [r1, r2, r3, r4, r5, r6, r7, r8, r9, r10, r11, r12]
leaders:
- id: t13
  input:
    kind: piecewise_constant
    times: [60.0, 61.5]
    values:
    - [0, 0]
    - [-0.5, 2.0]
    - [0, 0]
- id: t14
  input:
    kind: piecewise_constant
    times: [60.0, 61.5]
    values:
    - [0, 0]
    - [-0.5, 2.0]
    - [0, 0]
- id: t15
  input:
    kind: piecewise_constant
    times: [60.0, 61.5]
    values:
    - [0, 0]
    - [1.0, 1.0]
    - [0, 0]
- id: t16
  input:
    kind: piecewise_constant
    times: [60.0, 61.5]
    values:
    - [0, 0]
    - [2.0, -0.5]
    - [0, 0]
leader_initial:
  t13: [-2.0, 0.5, -2.0, 0.5]
  t14: [2.0, 0.5, -2.0, 0.5]
  t15: [2.0, 0.5, 2.0, 0.5]
  t16: [-2.0, 0.5, 2.0, 0.5]
phases:
- start: 0.0
  links:
  - {from: t13, to: r1}
  - {from: t14, to: r1}
  - {from: t15, to: r1}
  - {from: t16, to: r1}
  - {from: t13, to: r7}
  - {from: t14, to: r7}
  - {from: t15, to: r7}
  - {from: t16, to: r7}
  - {from: r1, to: r2}
  - {from: r2, to: r3}
  - {from: r3, to: r4}
  - {from: r4, to: r5}
  - {from: r5, to: r6}
  - {from: r7, to: r8}
  - {from: r8, to: r9}
  - {from: r9, to: r10}
  - {from: r10, to: r11}
  - {from: r11, to: r12}
  - {from: r12, to: r1}
  subgroups:
  - followers: *id001
    leaders: [t13, t14, t15, t16]
    formation:
      kind: ring
      amplitudes: [20.0, 2.0, 20.0, 2.0]
      omega: 0.1
      phase0: 0.0
      offsets: &id002 [0.0, 1.5707963267948966, 1.5707963267948966, 3.141592653589793]
- start: 60.0
  links:
  - {from: t13, to: r1}
  - {from: t14, to: r1}
  - {from: t15, to: r5}
  - {from: t16, to: r9}
  - {from: r1, to: r2}
  - {from: r2, to: r3}
  - {from: r3, to: r4}
  - {from: r5, to: r6}
  - {from: r6, to: r7}
  - {from: r7, to: r8}
  - {from: r9, to: r10}
  - {from: r10, to: r11}
  - {from: r11, to: r12}
  subgroups:
  - followers: [r1, r2, r3, r4]
    leaders: [t13, t14]
    formation:
      kind: ring
      amplitudes: [20.0, 2.0, 20.0, 2.0]
      omega: 0.1
      phase0: 0.0
      offsets: *id002
  - followers: [r5, r6, r7, r8]
    leaders: [t15]
    formation:
      kind: ring
      amplitudes: [15.0, 3.0, 15.0, 3.0]
      omega: 0.2
      phase0: 0.0
      offsets: *id002
  - followers: [r9, r10, r11, r12]
    leaders: [t16]
    formation:
      kind: ring
      amplitudes: [10.0, 3.0, 10.0, 3.0]
      omega: 0.3
      phase0: 0.0
      offsets: *id002
initial: {mode: uniform, low: -40.0, high: 40.0, seed: 2020}
integrator: {method: LSODA, record_interval: 0.1, rtol: 1.0e-06, atol: 1.0e-08}
settle_tol: 0.05
