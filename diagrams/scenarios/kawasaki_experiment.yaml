# The paper's experiment (K §6) as fixed in SPEC §3: two planar arms carry the
# 50 g block around a 30 mm circle, 3 s per revolution, 5 revolutions.
name: kawasaki_experiment
duration: 15.0
controller:
  type: hold
