# Sec. 5.4: six tri-rotors around a static target at (5, -5, 0) with zero attitude.
# The hexagon (radius 2 m, 2 m above the target) turns at 0.2 rad/s in the x-y
# plane and every UAV yaws to face its centre. Fig. 5.3 was lost: the three
# directed topologies below each have a spanning tree rooted at the leader 0
# (ERRATA) and are switched every 5 s. The ARE weights of (5.68) and (5.78) are
# not printed: documented choices here, with c above the bound of (5.70).
# Motor speeds saturate at 12,000 RPM and the servos answer 10 ms late.
kind: swarm
name: hu2020-trirotor-hexagon
title: "Thesis Sec. 5.4: six tri-rotors in a rotating hexagon facing the target, switching topologies"
duration: 50.0
uav: {max_rpm: 12000.0, servo_delay: 0.01}
design:
  Q: [1, 1, 1, 1, 1, 1, 4, 4, 4, 4, 4, 4]
  R: [1.0e-7, 1.0e-7, 1.0e-7, 1.0e-7, 1.0e-7, 1.0e-7]
  Q_obs: [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
  R_obs: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
  c: 1.0
leader: "0"
leader_state: [0, 0, 0, 0, 0, 0, 0, 0, 0, 5, -5, 0]
uavs: ["1", "2", "3", "4", "5", "6"]
topologies:
  - [{from: "0", to: "1"}, {from: "1", to: "2"}, {from: "2", to: "3"}, {from: "3", to: "4"}, {from: "4", to: "5"}, {from: "5", to: "6"}]
  - [{from: "0", to: "1"}, {from: "0", to: "4"}, {from: "1", to: "2"}, {from: "2", to: "3"}, {from: "4", to: "5"}, {from: "5", to: "6"}]
  - [{from: "0", to: "3"}, {from: "3", to: "2"}, {from: "2", to: "1"}, {from: "3", to: "4"}, {from: "4", to: "5"}, {from: "5", to: "6"}, {from: "6", to: "1"}]
switch_period: 5.0
formation: {kind: hexagon, radius: 2.0, omega: 0.2, height: 2.0}
start_box: 2.0
seed: 5
step: 0.005
record_interval: 0.05
