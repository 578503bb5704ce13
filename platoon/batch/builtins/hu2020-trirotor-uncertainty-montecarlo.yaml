# Monte-Carlo over model uncertainty (thesis Ch. 5, Sec. 5.4's robustness claim): the
# hu2020-trirotor-hexagon swarm, its controller and observer designed on the nominal Table 5.2
# UAV, flying true UAVs whose masses and inertias each draw a relative error, uniform with a
# standard deviation of 2 %, 5 % or 10 % (half-widths 3.5 %, 8.7 %, 17.3 %), 20 seeds per point,
# under the thesis's design (design.disturbance_observer: null) and our extension ({}: the
# disturbance observer with its default weights).
# Each seed draws every UAV's errors (plant.spread.seed only: the start positions stay those of
# the built-in). summary.csv reports per point the fraction that settles (settled_fraction, at
# 0.1 m and 0.05 rad) and the worst final formation and attitude errors (*_max).
title: "Sec. 5.4 Monte-Carlo: thesis vs disturbance observer under 2-10 % mass and inertia errors, 20 seeds each"
name: hu2020-trirotor-uncertainty-montecarlo
base: hu2020-trirotor-hexagon
set:
  plant.spread: {std: 0.05, distribution: uniform, parameters: [mass, inertia], seed: 0}
grid:
  design.disturbance_observer: [null, {}]
  plant.spread.std: [0.02, 0.05, 0.1]
seeds: 20
seed_fields: [plant.spread.seed]
metrics:
  - settling_time_s
  - final_max_formation_error_m
  - final_max_attitude_error_rad
  - max_motor_speed_rpm
  - saturated_fraction
