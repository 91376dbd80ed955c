# The paper's experiment (Figures 14 and 15): the engine at 1500 rpm on the dynamometer, the
# torque demand held at 20 ft-lbf, ramped to 70 ft-lbf, held, and ramped back; eleven runs with
# different cycle-to-cycle variability seeds, from the steady point torque_20.yaml trims to.
#
#   blockc run scenarios/torque_ramp.yaml        (--initial-state rest: from rest instead)
name: torque_ramp
plant: ../models/engine/engine4.blk
controller: ../controllers/engine_ctl.blk
backend: sim
duration: 60 s
frame: 100 us
params:
  plant.bus: 1                 # fuel, spark and throttle from the controller's channels
  plant.throttle_deg: 5        # the stepper's homed position (the controller's throttle_start)
  plant.ccv: 0.05              # cycle-to-cycle variability of the burn duration (5%)
  ctl.up_start: 10 s
  ctl.up_end: 20 s
  ctl.down_start: 35 s
  ctl.down_end: 50 s
seeds: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
seed_param: plant.seed
log: [ctl.demand, ctl.torque, ctl.throttle, ctl.spark, ctl.status, ctl.map, "ctl.pw[*]",
      "ctl.an[*].d90", ctl.d90_set, "ctl.an[*].a50", "ctl.fuel[*].trim", plant.t_brake,
      "plant.cyl[*].phi"]
decimate: 10                   # 1 ms
outputs:
  dir: ../out/torque_ramp
  plot: torque_ramp.png
  plot_signal: ctl.torque
  plot_reference: ctl.demand
summary:
  demand: ctl.demand
  response: ctl.torque
  rise: [ctl.up_start, ctl.up_end]                 # windows follow the ramp's parameters
  holds: [[5, ctl.up_start], [ctl.up_end + 5 s, ctl.down_start], [ctl.down_end + 5 s, 60]]
  burn_error: [["ctl.an[0].d90", ctl.d90_set], ["ctl.an[1].d90", ctl.d90_set],
               ["ctl.an[2].d90", ctl.d90_set], ["ctl.an[3].d90", ctl.d90_set]]
  ranges: {ctl.spark: deg, "plant.cyl[0].phi": afr}
initial_state: torque_20.yaml  # its operating point: trimmed first if not saved yet; each run
                               # goes on from there (t = 6.4 s) for its duration
