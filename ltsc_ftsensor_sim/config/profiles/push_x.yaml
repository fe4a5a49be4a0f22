# A constant 10 N push along the handle's x-axis from the start (held after the last
# keyframe). With the default gains (c_p = 1.4 mm/(N·s)) the tip moves at 14 mm/s.
format: ltsc-force-profile
version: 1
description: constant 10 N along x
interpolation: step
keyframes:
  - {t: 0.0, force: [10.0, 0.0, 0.0]}    # N, handle frame
  - {t: 10.0, force: [10.0, 0.0, 0.0]}
