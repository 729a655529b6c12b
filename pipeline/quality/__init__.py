"""Motion quality: how a transition's clip compares with the crossfade, and which one ships.

- ``kinematics``: clip frames -> bone positions, foot corners, lowest points (MuJoCo);
- ``metrics``: foot sliding, ground and self-penetration, end-pose error, seam jumps, jerk;
- ``selfcontact``: interpenetration of body parts that are not joined (measured only);
- ``crossfade``: the linear crossfade baseline; ``blend``: the inertialized crossfade;
- ``verdict``: the shipping targets and the verdict; ``motion``: one transition measured;
- ``record``: which clip ships and the JSON record of why (sidecar, ``graph.json``).

Used by the export (which computes and records the verdicts) and the report (which shows them).
"""
