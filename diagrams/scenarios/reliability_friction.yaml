# Reliability (issue 6): kawasaki_experiment with joint Coulomb friction in
# the simulated arms that no model file has (diagrams/station/hardware.py,
# systems/hardware/coulomb_friction.py): unmodelled for every controller. The adaptive
# arm controllers (K 28) carry Coulomb columns in their regressor and start
# them at zero, like every other estimate.
name: reliability_friction
duration: 15.0
log_period: 0.002
controller:
  type: kawasaki
  kawasaki:
    variant: adaptive
plant_friction:
  # N m per joint, every arm: about 10 % of the joints' peak torques on the
  # circle (0.2-0.4 N m), a small geared joint's dry friction.
  coulomb: {all: [0.02, 0.02, 0.01]}
  velocity_scale: 0.01
