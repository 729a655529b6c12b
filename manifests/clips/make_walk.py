import numpy as np, sys
hip = [20, 16, 5, -7, -12, -6, 5, 16]
knee = [3, 15, 10, 5, 30, 50, 60, 25]
ankle = [0, -5, -8, -8, 12, 10, 0, -3]
T, v = 1.0, 1.2
lines = ["# Walk: a plausible walking cycle at 1.2 m/s, 1.0 s per cycle (two steps), two cycles.",
         "# Sagittal joint curves shaped after Winter's gait data (hip -12..20, knee 3..60, ankle",
         "# -8..12 degrees), arms swinging against the legs; root height follows the lowest foot.",
         "# Written by a short script from 8 phase keys per cycle; edit the keys directly.",
         'name = "walk"', 'rig = "humanoid30"', "fps = 60", 'interpolation = "periodic"', "ground = true", ""]
n = 8
for c in range(2):
    for k in range(n + (1 if c == 1 else 0)):
        i = k % n
        t = c * T + k * T / n
        j = (i + n // 2) % n
        cs = np.cos(2 * np.pi * i / n)
        joints = {
            "Spine_bend": 4.0, "Spine_twist": round(4 * cs, 2), "Head_nod": -3.0,
            "LeftUpperArm_updown": -80.0, "RightUpperArm_updown": -80.0,
            "LeftUpperArm_frontback": round(-15 * cs, 2), "RightUpperArm_frontback": round(15 * cs, 2),
            "LeftLowerArm_flex": round(20 + 8 * max(0, -cs), 2), "RightLowerArm_flex": round(20 + 8 * max(0, cs), 2),
            "LeftUpperLeg_flex": hip[i], "RightUpperLeg_flex": hip[j],
            "LeftLowerLeg_flex": knee[i], "RightLowerLeg_flex": knee[j],
            "LeftFoot_flex": ankle[i], "RightFoot_flex": ankle[j],
        }
        roll = round(2 * np.sin(2 * np.pi * i / n), 2)
        lines += ["[[keys]]", f"t = {t:.4f}", f"root_pos = [{v * t:.4f}, {0.02 * np.sin(2*np.pi*i/n):.4f}, 0.95]",
                  f"root_rot = [{roll}, 3.0, 0.0]",
                  "joints = { " + ", ".join(f"{k2} = {float(v2)}" for k2, v2 in joints.items()) + " }", ""]
open("manifests/clips/walk.toml", "w").write("\n".join(lines))
