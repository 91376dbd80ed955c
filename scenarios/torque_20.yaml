# The operating point the paper's experiment starts from: the engine at 1500 rpm on the
# dynamometer with the controller holding 20 ft-lbf, run until it is steady. One run without
# cycle-to-cycle variability, so the point is the same every time; scenarios/torque_ramp.yaml
# starts its eleven runs from it (initial_state: torque_20.yaml), each with its own seed.
#
#   blockc run scenarios/torque_20.yaml
name: torque_20
plant: ../models/engine/engine4.blk
controller: ../controllers/engine_ctl.blk
duration: 8 s                  # at most: before the ramp's start at 10 s
frame: 100 us
params:
  plant.bus: 1                 # as scenarios/torque_ramp.yaml
  plant.throttle_deg: 5
  plant.ccv: 0                 # no cycle-to-cycle variability: one deterministic point
trim:
  window: 0.4 s                # five engine cycles at 1500 rpm
  steady:                      # the change of each mean from one window to the next
    ctl.torque: 0.01 ftlbf
    ctl.throttle: 0.05 deg
    ctl.spark: 0.02 deg
    "ctl.fuel[*].trim": 0.002
log: [ctl.demand, ctl.map, "ctl.pw[*]", "ctl.an[*].d90", plant.t_brake]
decimate: 10                   # 1 ms
outputs:
  dir: ../out/torque_20
