"""Writes humanoid30.xml and bones.toml from the anthropometric data below (run once; the
outputs are the rig's data and are committed). Not imported by the package.

Segment masses: fractions of total body mass from D. A. Winter, *Biomechanics and Motor Control
of Human Movement*, 4th ed. (2009), Table 4.1 (after Dempster 1955): hand 0.006, forearm 0.016,
upper arm 0.028, foot 0.0145, leg (shank) 0.0465, thigh 0.100, head and neck 0.081,
thorax 0.216 + abdomen 0.139 (our Spine body, 0.355), pelvis 0.142 (our Hips body).
Segment lengths: fractions of height H from the same source (Fig. 4.1): thigh 0.245 H,
shank 0.246 H, upper arm 0.186 H, forearm 0.146 H, hand 0.108 H, foot length 0.152 H,
shoulder height 0.818 H, hip joint height 0.530 H, ankle height 0.039 H.
Total mass 70 kg, height 1.75 m.

PD gains: kp per joint (N m/rad, table KP below) is set by the load the joint carries. A leg or
spine joint holds the body above it in stance, and gravity acts on that body as a negative
stiffness of m g h (about 70 kg * 9.81 m/s^2 * 1 m = 690 N m/rad at the ankles of a standing
character): each servo must be stiffer than that or a held pose topples, so legs and spine get
1200-1500 N m/rad per joint. An arm or neck joint carries only its distal limb. kd = 2 * zeta * sqrt(kp * I_j) with zeta = 1, where I_j is the inertia of the joint's
distal subtree about the joint (computed from the model at rest by this script): critically
damped in swing. The optimizer's time-varying torque limit (<= 100 N m) is what makes a servo
soft or stiff.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

H, M = 1.75, 70.0
FRAC = {"Hips": 0.142, "Spine": 0.355, "Head": 0.081, "UpperArm": 0.028, "LowerArm": 0.016,
        "Hand": 0.006, "UpperLeg": 0.100, "LowerLeg": 0.0465, "Foot": 0.0145}
ZETA = 1.0
KP = {"Spine": (1500, 1500, 500), "Head": (150, 150, 80), "UpperArm": (200, 200, 60),
      "LowerArm": (100,), "Hand": (20, 20, 15), "UpperLeg": (1500, 1500, 300), "LowerLeg": (1500,),
      "Foot": (1200,)}
HERE = Path(__file__).resolve().parent

# (joint suffix, axis, range deg) per body; L/R mirrored axes are given for the left side and
# the right side negates the components listed in MIRROR.
JOINTS = {
    "Spine": [("bend", (0, 1, 0), (-25, 60)), ("side", (1, 0, 0), (-30, 30)), ("twist", (0, 0, 1), (-40, 40))],
    "Head": [("nod", (0, 1, 0), (-40, 55)), ("tilt", (1, 0, 0), (-35, 35)), ("turn", (0, 0, 1), (-70, 70))],
    "UpperArm": [("updown", (1, 0, 0), (-88, 100)), ("frontback", (0, 0, -1), (-40, 110)), ("twist", (0, 1, 0), (-80, 80))],
    "LowerArm": [("flex", (0, 0, -1), (0, 145))],
    "Hand": [("updown", (1, 0, 0), (-70, 70)), ("inout", (0, 0, -1), (-30, 30)), ("twist", (0, 1, 0), (-80, 80))],
    "UpperLeg": [("flex", (0, -1, 0), (-25, 120)), ("abduct", (1, 0, 0), (-25, 45)), ("twist", (0, 0, 1), (-35, 35))],
    "LowerLeg": [("flex", (0, 1, 0), (0, 145))],
    "Foot": [("flex", (0, 1, 0), (-35, 50))],
}
GROUP = {"Spine": "other", "Head": "other", "UpperArm": "arms", "LowerArm": "arms", "Hand": "arms",
         "UpperLeg": "legs", "LowerLeg": "legs", "Foot": "legs"}
IMPORTANCE = {"Hips": 1, "Spine": 1, "Head": 2}  # arms and legs: 2 (docs/design.md#rig)


def mirror_axis(kind: str, axis):
    """Right-side axis for a left-side axis so that positive angles mean the same motion."""
    x, y, z = axis
    if kind in ("UpperArm", "LowerArm", "Hand"):  # arm lies along +Y (left) / -Y (right)
        return (-x, y, -z)
    if kind in ("UpperLeg",):
        return (-x, y, -z)  # abduction and twist mirror, flexion does not
    return axis


def fmt(v):
    return " ".join(f"{c:.6g}" for c in v)


def body_tree():
    """(name, parent, pos in parent, kind, side, geoms) for the 15 bodies, T-pose, Z up, +X forward."""
    seg = {"thigh": 0.245 * H - 0.0037, "shank": 0.246 * H - 0.0055, "uarm": 0.186 * H - 0.03,
           "farm": 0.146 * H - 0.0155}
    bodies = [
        ("Hips", None, (0, 0, 0.975), "Hips", "", [
            ("box", {"size": (0.085, 0.135, 0.075), "pos": (0, 0, 0)}, 1.0)]),
        ("Spine", "Hips", (0, 0, 0.08), "Spine", "", [
            ("capsule", {"fromto": (0, -0.07, 0.12, 0, 0.07, 0.12), "size": (0.11,)}, 0.45),
            ("capsule", {"fromto": (0, -0.1, 0.3, 0, 0.1, 0.3), "size": (0.12,)}, 0.55)]),
        ("Head", "Spine", (0, 0, 0.45), "Head", "", [
            ("capsule", {"fromto": (0, 0, 0, 0, 0, 0.06), "size": (0.05,)}, 0.2),
            ("sphere", {"pos": (0.01, 0, 0.13), "size": (0.105,)}, 0.8)]),
    ]
    for side, s in (("Left", 1), ("Right", -1)):
        bodies += [
            (f"{side}UpperArm", "Spine", (0, s * 0.19, 0.37), "UpperArm", side, [
                ("capsule", {"fromto": (0, s * 0.03, 0, 0, s * seg["uarm"], 0), "size": (0.045,)}, 1.0)]),
            (f"{side}LowerArm", f"{side}UpperArm", (0, s * (seg["uarm"] + 0.03), 0), "LowerArm", side, [
                ("capsule", {"fromto": (0, s * 0.02, 0, 0, s * seg["farm"], 0), "size": (0.038,)}, 1.0)]),
            (f"{side}Hand", f"{side}LowerArm", (0, s * (seg["farm"] + 0.0155), 0), "Hand", side, [
                ("box", {"pos": (0, s * 0.085, 0), "size": (0.045, 0.07, 0.02)}, 1.0)]),
            (f"{side}UpperLeg", "Hips", (0, s * 0.09, -0.065), "UpperLeg", side, [
                ("capsule", {"fromto": (0, 0, -0.03, 0, 0, -seg["thigh"] + 0.03), "size": (0.07,)}, 1.0)]),
            (f"{side}LowerLeg", f"{side}UpperLeg", (0, 0, -seg["thigh"]), "LowerLeg", side, [
                ("capsule", {"fromto": (0, 0, -0.03, 0, 0, -seg["shank"] + 0.04), "size": (0.05,)}, 1.0)]),
            (f"{side}Foot", f"{side}LowerLeg", (0, 0, -seg["shank"]), "Foot", side, [
                ("box", {"pos": (0.07, 0, -0.04), "size": (0.13, 0.045, 0.03)}, 1.0)]),
        ]
    return bodies


def joints_of(name, kind, side):
    out = []
    for suffix, axis, rng in JOINTS.get(kind, []):
        ax = mirror_axis(kind, axis) if side == "Right" else axis
        out.append((f"{name}_{suffix}", ax, rng))
    return out


def geom_xml(name, i, gtype, attrs, mass, kind):
    parts = [f'name="{name}_geom{i}"', f'type="{gtype}"', f'mass="{mass:.6g}"']
    for k, v in attrs.items():
        parts.append(f'{k}="{fmt(v)}"')
    cls = "foot" if kind == "Foot" else "limb"
    return f'<geom class="{cls}" {" ".join(parts)}/>'


def write_mjcf(gains):
    bodies = body_tree()
    children = {}
    for b in bodies:
        children.setdefault(b[1], []).append(b)
    lines, order = [], []

    def emit(b, depth):
        name, parent, pos, kind, side, geoms = b
        ind = "  " * depth
        lines.append(f'{ind}<body name="{name}" pos="{fmt(pos)}">')
        if parent is None:
            lines.append(f'{ind}  <freejoint name="root"/>')
        for jname, axis, rng in joints_of(name, kind, side):
            lines.append(f'{ind}  <joint name="{jname}" axis="{fmt(axis)}" range="{rng[0]} {rng[1]}"/>')
            order.append(jname)
        total = M * FRAC[kind]
        for i, (gtype, attrs, share) in enumerate(geoms):
            lines.append(f"{ind}  " + geom_xml(name, i, gtype, attrs, total * share, kind))
        for c in children.get(name, []):
            emit(c, depth + 1)
        lines.append(f"{ind}</body>")

    emit(children[None][0], 2)
    acts = []
    for jname in order:  # actuator i drives hinge i (qpos 7 + i): one order everywhere
        if True:
            kp, kd = gains.get(jname, (100.0, 10.0))
            acts.append(f'    <position name="{jname}" joint="{jname}" kp="{kp:.4g}" kv="{kd:.4g}" '
                        f'forcelimited="true" forcerange="-100 100"/>')
    xml = TEMPLATE.format(bodies="\n".join(lines), actuators="\n".join(acts))
    (HERE / "humanoid30.xml").write_text(xml)
    return bodies


TEMPLATE = """<!-- humanoid30: 15 bodies named by the required Unity Mecanim bones, 30 actuated hinge DOF, free
     root; 70 kg, 1.75 m, Z up, facing +X, T-pose at zero angles. Written by make_mjcf.py from
     Winter (2009) Table 4.1; see that script for the sources and the gain rule. -->
<mujoco model="humanoid30">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.004166666666666667" integrator="implicitfast" solver="Newton" iterations="30"
          ls_iterations="10">
    <flag warmstart="enable"/>
  </option>
  <size memory="4M"/>
  <default>
    <joint limited="true" armature="0.02" damping="0.5" stiffness="0"/>
    <geom condim="3" friction="1.0 0.02 0.002" solref="0.01 1" solimp="0.9 0.95 0.001"/>
    <default class="limb">
      <geom contype="2" conaffinity="1" rgba="0.72 0.62 0.52 1"/>
    </default>
    <default class="foot">
      <geom contype="2" conaffinity="1" rgba="0.3 0.3 0.35 1" friction="1.2 0.02 0.002"/>
    </default>
    <default class="world">
      <geom contype="1" conaffinity="2" rgba="0.55 0.6 0.55 1"/>
    </default>
  </default>
  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="ground" class="world" type="plane" size="50 50 0.1"/>
{bodies}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


def compute_gains():
    """kp, kd per joint from the distal subtree inertia about the joint (see module docstring)."""
    import mujoco

    write_mjcf({})
    m = mujoco.MjModel.from_xml_path(str(HERE / "humanoid30.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    gains = {}
    for j in range(1, m.njnt):
        b = m.jnt_bodyid[j]
        axis = d.xaxis[j]
        anchor = d.xanchor[j]
        inertia = 0.0
        for c in range(m.nbody):
            k = c
            while k != 0 and k != b:
                k = m.body_parentid[k]
            if k != b:
                continue
            r = d.xipos[c] - anchor
            r_perp = r - np.dot(r, axis) * axis
            rot = d.ximat[c].reshape(3, 3)
            i_axis = axis @ rot @ np.diag(m.body_inertia[c]) @ rot.T @ axis
            inertia += i_axis + m.body_mass[c] * np.dot(r_perp, r_perp)
        inertia += m.dof_armature[m.jnt_dofadr[j]]
        name = m.joint(j).name
        body, suffix = name.split("_")
        kind = body.replace("Left", "").replace("Right", "")
        idx = [js[0] for js in JOINTS[kind]].index(suffix)
        kp = float(KP[kind][idx])
        gains[name] = (kp, 2 * ZETA * math.sqrt(kp * inertia))
    return gains


if __name__ == "__main__":
    g = compute_gains()
    write_mjcf(g)
    for k, v in g.items():
        print(f"{k:24s} kp={v[0]:8.2f} kd={v[1]:7.2f}")


def write_bones():
    """bones.toml: rig bone -> MuJoCo body and joints, torque group, importance k_j."""
    out = [
        "# humanoid30 bone map: each rig bone (= Unity Mecanim humanoid bone name) -> MuJoCo body,",
        "# its hinge joints in order, torque group and pose-goal importance k_j (docs/design.md#rig).",
        "# Written by make_mjcf.py; rest offsets are read from the MJCF body positions.",
        "",
        "[rig]",
        'model = "humanoid30.xml"',
        'root = "Hips"',
        'torque_groups = ["arms", "legs", "other"]',
        "torque_max = 100.0          # N m, upper bound of every group's limit",
        'vital = { head = "Head", chest = "Spine" }',
        'feet = ["LeftFoot", "RightFoot"]',
        "goal_rate = 60.0            # Hz: goal frames; physics steps in between",
        "",
    ]
    for name, parent, _, kind, side, _ in body_tree():
        joints = [j[0] for j in joints_of(name, kind, side)]
        out += [f"[bones.{name}]", f'body = "{name}"',
                f'parent = "{parent}"' if parent else 'parent = ""',
                "joints = [" + ", ".join(f'"{j}"' for j in joints) + "]",
                f'group = "{GROUP.get(kind, "")}"',
                f"importance = {IMPORTANCE.get(kind, 2)}", ""]
    (HERE / "bones.toml").write_text("\n".join(out))


if __name__ == "__main__":
    write_bones()
