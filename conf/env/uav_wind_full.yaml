# uav_wind with orientation and angular velocity fed to the discriminator too.
defaults:
  - uav_wind
  - _self_
name: uav_wind_full
schema:
  fields:
    thrust_dir: {kind: vector, columns: [dx, dy, dz]}
    omega: {kind: axial, columns: [wx, wy, wz]}
    yaw: {kind: angle, columns: [yaw], about: z}
