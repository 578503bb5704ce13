# Ten heterogeneous vehicles (1,200 to 15,000 kg, engine lags 0.2 to 0.9 s, two trucks and a bus)
# on two-predecessor following at 23 m/s, each keeping its own 3 m bumper gap behind whatever is
# ahead of it. v5, behind the 12 m truck, loses both its links from 15 s to 25 s; 1,500 veh/h drive
# beside the platoon. Written for the tests of safe switching between the fallback and the law.
name: heterogeneous-cutoff
title: "Ten heterogeneous vehicles, one cut off for 10 s, background traffic beside them"
backend: sumo
duration: 80.0
vehicles:
  - {id: v0, mass: 1500, tau: 0.5}
  - {id: v1, mass: 1200, tau: 0.2}
  - {id: v2, vclass: delivery, mass: 3500, tau: 0.6}
  - {id: v3, mass: 1800, tau: 0.35}
  - {id: v4, vclass: truck, mass: 15000, tau: 0.9, length: 12.0}
  - {id: v5, mass: 1400, tau: 0.3}
  - {id: v6, vclass: truck, mass: 8000, tau: 0.7}
  - {id: v7, mass: 2200, tau: 0.5}
  - {id: v8, vclass: bus, mass: 12000, tau: 0.85}
  - {id: v9, mass: 1600, tau: 0.4}
initial:
  leader: {position: 400.0, speed: 23.0}
leader_input: {kind: piecewise_constant, times: [10.0, 12.0], values: [0.0, 1.0, 0.0]}
spacing: {policy: vehicle, standstill: 3.0}
topology:
  preset: tpf
  events:
    - {t: 15.0, kind: fail, links: [{from: v3, to: v5}, {from: v4, to: v5}]}
    - {t: 25.0, kind: restore, links: [{from: v3, to: v5}, {from: v4, to: v5}]}
integrator: {method: rk4, step: 0.002, record_interval: 0.1}
sumo:
  network: highway
  background: [{lane: 1, vehs_per_hour: 1500}]
