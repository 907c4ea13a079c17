# The default environment (EnvConfig): room, camera and step sizes.
room: default
motion: kinematic
forward_step_m: 0.10
turn_step_deg: 15.0
camera:
  width: 84
  height: 84
  fov: 60.0
  height_m: 0.29
