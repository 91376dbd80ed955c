# A design study at the paper's operating point (1500 rpm on the dynamometer, the throttle
# where the controller's feedforward puts it for 20 ft-lbf): the spark advance swept with
# every loop of the controller open (scheduled spark and fuel, the throttle on its feedforward
# alone), at two levels of cycle-to-cycle variability. The torque against the advance is the
# engine's spark curve, its top the best advance for torque (MBT); the burn's 50% angle moves
# with the advance.
#
#   blockc run scenarios/spark_study.yaml          (docs/studies.md)
name: spark_study
plant: ../models/engine/engine4.blk
controller: ../controllers/engine_ctl.blk
duration: 8 s
frame: 100 us
params:
  plant.bus: 1                 # fuel, spark and throttle from the controller's channels
  plant.throttle_deg: 5        # the stepper's homed position (the controller's throttle_start)
  ctl.closed_loop: 0           # scheduled spark and fuel: the advance is the study's
  ctl.kp_air: 0                # the throttle on the feedforward alone: the torque free
  ctl.ki_air: 0
seeds: [1, 2]
seed_param: plant.seed
log: [ctl.throttle, ctl.torque, ctl.spark, "ctl.an[0].a50", "ctl.an[0].d90"]
decimate: 10                   # 1 ms
sweep:
  grid:
    ctl.spark_sched: {from: 10 deg, to: 40 deg, steps: 7}
    plant.ccv: [0, 0.05]
metrics:
  torque: {mean: ctl.torque, from: 5 s}
  throttle: {mean: ctl.throttle, from: 5 s}
  a50: {mean: "ctl.an[0].a50", from: 5 s}
  d90: {mean: "ctl.an[0].d90", from: 5 s}
outputs:
  dir: ../out/spark_study
  plot: spark_study.png        # the torque against the advance, a line per ccv
  plot_metric: torque
  plot_signal: ctl.torque      # spark_study_cases.png: the torque over the cases
