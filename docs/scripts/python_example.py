"""docs/python.md's worked example: render two panoramas in corner_room, estimate
the optic flow between them, sample it on the circle of bearings and steer.
Run: PYTHONPATH=build/python /usr/bin/python3 docs/scripts/python_example.py"""

import math

import numpy as np

import wallflow

world = wallflow.load_world("corner_room")
x, y, z, yaw = world.start                      # 1 m from a wall, the wall on the left
speed, dt = 0.5, 0.05                           # m/s forward, s between the frames
W, H = 720, 64
renderer = wallflow.Renderer(world, camera=f"cylinder:{W}x{H}:60")

# Two frames dt apart at constant forward speed (a pure translation: no derotation needed).
frame = renderer.render(pose=(x, y, z, yaw), velocity=speed, dt=dt, grey=True)
second = renderer.render(pose=(x + speed * dt * math.cos(yaw), y + speed * dt * math.sin(yaw), z, yaw),
                         grey=True)
flow_px = wallflow.estimate_flow(frame["image"], second["image"], method="dis-fast",
                                 camera=f"cylinder:{W}x{H}:60")
truth = np.where(frame["valid"][..., None], frame["flow"], np.nan)
epe = np.linalg.norm(flow_px - truth, axis=2)
print(f"endpoint error against the true flow: median {np.nanmedian(epe):.3f} px "
      f"over {np.isfinite(epe).sum()} pixels")

# The horizon rows' horizontal flow as angular flow on the circle: azimuth
# alpha = pi (1 - 2 u / W), so one pixel to the right is -2 pi / W rad.
bearings = wallflow.bearings(80)
columns = np.floor(W * (1 - bearings / math.pi) / 2).astype(int) % W
rows = slice(H // 2 - 2, H // 2 + 2)


def circle_flow(flow):
    horizon = np.nanmean(flow[rows, :, 0], axis=0)            # px per frame, NaN: unmeasured
    return -horizon[columns] * (2 * math.pi / W) / dt         # rad/s, anticlockwise positive


measured, true_circle = circle_flow(flow_px), circle_flow(truth)
valid = np.isfinite(measured)
follower = wallflow.WallFollower2D(side="auto", mu_ref=speed / 1.0, steering_gain=2.0)
command = follower.update(np.where(valid, measured, 0.0), valid)
ideal = follower.update(np.nan_to_num(true_circle), np.isfinite(true_circle))
print(f"{valid.sum()} of 80 bearings measured; estimated flow: q = {command['q']:+.4f}, "
      f"mu = {command['mu']:.4f} 1/s, yaw rate {command['yaw_rate']:+.4f} rad/s ({command['side']} wall)")
print(f"true flow: q = {ideal['q']:+.4f}, mu = {ideal['mu']:.4f} 1/s, yaw rate {ideal['yaw_rate']:+.4f} rad/s")

# The whole closed loop, as `wallflow sim` flies it.
run = wallflow.sim(world="corner_room", sensor="ideal", duration="60s", seed=1)
t, clearance = run["trajectory"]["t"], run["trajectory"]["clearance"]
print(f"sim: {run['summary']['steps']} steps, {run['summary']['collisions']} collisions, "
      f"clearance {clearance.min():.3f}..{clearance.max():.3f} m over {t[-1]:.0f} s")
