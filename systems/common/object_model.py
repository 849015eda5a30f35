"""Physical constants of the object's model (its dynamics are the task space's:
systems/common/task_space.py, K 6-7)."""

# Standard gravity (m/s^2): g_o = m g along the world's z axis (K 6).
STANDARD_GRAVITY = 9.81
