"""The rendered datasets: the scenes, figures and photo effects behind Problems 3 and 4's data.

    stop_signs           the stop_sign / pedestrian / neg set of Problem 4 (`hw2 data signs`)
    pedestrian_windows   the INRIA-style 128 x 64 windows of Problem 3 (`hw2 data pedestrians`)
    streets              street, plaza and indoor scenes at human scale (the pedestrian windows' scenes)
    people               articulated human figures (both datasets)
    signs                sign faces and sign bodies (the stop sign and the other signs of Problem 4)
    workers              the rendering processes (HW2_WORKERS) and their ordered pool

The photo effects every rendered image goes through are `hw2lib.photo`'s, the textures
`hw2lib.sim.textures`'.

They render with `hw2lib.sim` (its renderer, worlds and textures) and write the file formats the
problem packages read (`hw2lib.transfer.data`, `hw2lib.pedestrians.data`). Importing this package
imports `hw2lib.sim` first, which chooses the OpenGL platform before MuJoCo is imported.
"""

import hw2lib.sim  # noqa: F401  (first: it sets MUJOCO_GL before anything imports mujoco)
