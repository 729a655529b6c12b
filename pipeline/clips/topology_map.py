"""Guessing a humanoid's bone map from its hierarchy and rest pose (no bone names needed).

Used by ``bonemaps.resolve_bone_map`` for the rig bones no built-in name map reaches. The
method (``docs/clips.md``, *The topology fallback*), on the rest pose's joint positions:

1. **Limb pairs.** Two child branches of one joint are a *pair* when they have as many joints
   each (at least 2), reach as far (within 15 %) and start as far from the joint (within 15 %
   of the reach). Pairs inside another pair's branch (fingers, palms, toes) do not count; of
   the others, the two reaching farthest are the legs and the arms. The legs are the pair
   whose branches point away from the other pair's joint (the feet hang below the hips).
2. **Hips, spine, up.** The hips are the legs' joint (or the lowest common ancestor of the
   legs' and the arms' joints when neither holds the other); the rig's ``Spine`` (the whole
   torso) is the arms' joint, the chest. Up is hips -> chest.
3. **Limb joints.** Along each limb's main path (from the branch, always into the child that
   reaches farthest), the upper, middle and end joint (hip, knee, ankle; shoulder, elbow,
   wrist) are the three in order whose bone lengths fit the rig's proportions best (upper /
   lower bone, and what lies beyond the end / lower bone), a joint sitting on the branch
   point (CMU's ``LHipJoint``) or a zero-length bone not taken, and for a leg the chain
   turning forward at the ankle (the foot). Joints a name map already found stay fixed.
4. **Head.** Along the chest's farthest-reaching branch that is not an arm: the first joint
   with several children (eyes, jaw, a head-top end), else the last joint, but the parent of
   a last joint named like an end marker (``HeadTop_End``, ``head_nub``).
5. **Sides.** Left = up x forward, forward being where the feet point (ankle -> toe or the
   BVH ``End Site``); without toes, the joints' side markers (``L``/``Left``...); without
   those, glTF's, Blender's and BVH's convention that a character's left is +X.

``guess_humanoid`` returns a ``TopologyGuess``: rig bone -> joint and a line per guess saying
what it found and why (``clip-info`` prints them).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

LEG_RATIO = 1.0  # thigh / shin of the rig (humanoid30: 0.425 / 0.425 m)
ARM_RATIO = 1.27  # upper arm / forearm (0.3255 / 0.2555 m)
LEG_BEYOND = 0.48  # ankle -> toe tip / shin
ARM_BEYOND = 0.61  # wrist -> finger tip / forearm
_END_NAME = re.compile(r"(end|top|nub|tip)$", re.IGNORECASE)


@dataclass(frozen=True)
class TopologyGuess:
    """rig bone -> joint name for every rig bone the topology placed; ``notes``: per decision
    the rig bones it concerns and a line saying what was found and how; ``problems``: the
    parts it could not place, and why."""

    rig_to_source: dict[str, str]
    notes: tuple[tuple[tuple[str, ...], str], ...]
    problems: tuple[str, ...]

    def notes_for(self, bones) -> list[str]:
        """The note lines about any of ``bones``."""
        return [line for about, line in self.notes if set(about) & set(bones)]


class _Tree:
    """Joint hierarchy and rest positions with per-joint reach (farthest path length below,
    End Site tips included) and subtree size."""

    def __init__(self, names, parents, rest_pos, tips):
        self.names, self.parents = list(names), list(parents)
        self.pos = np.asarray(rest_pos, dtype=float)
        self.tips = {int(j): np.asarray(p, dtype=float) for j, p in tips}
        self.kids: list[list[int]] = [[] for _ in self.names]
        for j, p in enumerate(self.parents):
            if p >= 0:
                self.kids[p].append(j)
        self.size = float(np.ptp(self.pos, axis=0).max()) or 1.0
        self.reach = np.zeros(len(self.names))
        self.count = np.ones(len(self.names), dtype=int)
        for j in self._bottom_up():
            tip = self.tips.get(j)
            best = float(np.linalg.norm(tip - self.pos[j])) if tip is not None else 0.0
            for c in self.kids[j]:
                best = max(best, self.bone(j, c) + self.reach[c])
                self.count[j] += self.count[c]
            self.reach[j] = best

    def _bottom_up(self) -> list[int]:
        order, stack = [], [j for j, p in enumerate(self.parents) if p < 0]
        while stack:
            j = stack.pop()
            order.append(j)
            stack.extend(self.kids[j])
        return order[::-1]

    def bone(self, j: int, c: int) -> float:
        return float(np.linalg.norm(self.pos[c] - self.pos[j]))

    def path(self, start: int) -> list[int]:
        """``start`` and its farthest-reaching descendants, one per level; of children that
        start at one point (a fan of palm bones) the one heading on most straight."""
        out = [start]
        while self.kids[out[-1]]:
            j = out[-1]
            far = max(self.kids[j], key=lambda c: (self.bone(j, c) + self.reach[c], -c))
            fan = [c for c in self.kids[j]
                   if np.linalg.norm(self.pos[c] - self.pos[far]) < 1e-3 * self.size]
            if len(fan) > 1 and self.parents[j] >= 0:
                heading = self.pos[j] - self.pos[self.parents[j]]
                far = max(fan, key=lambda c: (self._straightness(c, heading), -c))
            out.append(far)
        return out

    def _straightness(self, c: int, heading: np.ndarray) -> float:
        """Cosine between ``heading`` and joint c -> the end of its farthest path."""
        d = self.end_point(self.path(c)) - self.pos[c]
        return float(d @ heading) / (np.linalg.norm(d) * np.linalg.norm(heading) + 1e-12)

    def end_point(self, path: list[int]) -> np.ndarray:
        last = path[-1]
        return self.tips.get(last, self.pos[last])

    def inside(self, j: int, root: int) -> bool:
        while j >= 0:
            if j == root:
                return True
            j = self.parents[j]
        return False


def _pairs(t: _Tree) -> list[tuple[int, int, int]]:
    """(joint, branch, branch) of every limb pair, outermost first (see the module doc)."""
    found = []
    for j, kids in enumerate(t.kids):
        cands = [c for c in kids if t.count[c] >= 2]
        for i, a in enumerate(cands):
            for b in cands[i + 1:]:
                ra, rb = t.bone(j, a) + t.reach[a], t.bone(j, b) + t.reach[b]
                if (t.count[a] == t.count[b] and abs(ra - rb) <= 0.15 * max(ra, rb)
                        and abs(t.bone(j, a) - t.bone(j, b)) <= 0.15 * max(ra, rb)):
                    found.append((j, a, b))
    outer = [p for p in found if not any(t.inside(p[0], q[1]) or t.inside(p[0], q[2])
                                         for q in found if q is not p)]
    return sorted(outer, key=lambda p: -(t.bone(p[0], p[1]) + t.reach[p[1]]))


def _pointing_away(t: _Tree, pair, other: int) -> float:
    """Mean cosine between the pair's limbs (joint -> far end) and joint -> ``other``."""
    j = pair[0]
    to_other = t.pos[other] - t.pos[j]
    cos = []
    for limb in pair[1:]:
        d = t.end_point(t.path(limb)) - t.pos[j]
        cos.append(float(d @ to_other) / (np.linalg.norm(d) * np.linalg.norm(to_other) + 1e-12))
    return float(np.mean(cos))


def _lca(t: _Tree, a: int, b: int) -> int:
    seen = set()
    while a >= 0:
        seen.add(a)
        a = t.parents[a]
    while b not in seen:
        b = t.parents[b]
    return b


def _limb_cost(t: _Tree, path: list[int], branch: int, r: int, m: int, e: int,
               leg: bool) -> float:
    """How badly path[r], path[m], path[e] fit as upper, middle and end joint."""
    p = [t.pos[path[k]] for k in (r, m, e)]
    up, low = np.linalg.norm(p[1] - p[0]), np.linalg.norm(p[2] - p[1])
    if min(up, low) < 0.02 * t.size:
        return np.inf
    beyond = sum(t.bone(path[k], path[k + 1]) for k in range(e, len(path) - 1))
    tip = t.tips.get(path[-1])
    beyond += float(np.linalg.norm(tip - t.pos[path[-1]])) if tip is not None else 0.0
    ratio, far = (LEG_RATIO, LEG_BEYOND) if leg else (ARM_RATIO, ARM_BEYOND)
    cost = np.log(up / low / ratio) ** 2 + 0.25 * np.log((beyond + 1e-3 * t.size) / low / far) ** 2
    if np.linalg.norm(p[0] - t.pos[branch]) < 0.01 * t.size:
        cost += 1.0
    if leg:
        nxt = t.pos[path[e + 1]] if e + 1 < len(path) else tip
        if nxt is not None:
            d, leg_dir = nxt - p[2], p[2] - p[0]
            cos = float(d @ leg_dir) / (np.linalg.norm(d) * np.linalg.norm(leg_dir) + 1e-12)
            cost += 1.0 if cos > np.cos(np.radians(30.0)) else 0.0
    return float(cost)


def _decode_limb(t: _Tree, branch: int, start: int, known: dict[int, int], leg: bool
                 ) -> tuple[int, int, int] | None:
    """(upper, middle, end) joints of one limb; ``known``: role (0, 1, 2) -> joint fixed by
    a name map (used when on the path)."""
    path = t.path(start)
    fixed = {role: path.index(j) for role, j in known.items() if j in path}
    best, best_cost = None, np.inf
    n = len(path)
    for r in range(n):
        for m in range(r + 1, n):
            for e in range(m + 1, n):
                if any((r, m, e)[role] != k for role, k in fixed.items()):
                    continue
                cost = _limb_cost(t, path, branch, r, m, e, leg)
                if cost < best_cost:
                    best, best_cost = (path[r], path[m], path[e]), cost
    return best


def _head(t: _Tree, chest: int, arms: tuple[int, int]) -> int | None:
    others = [c for c in t.kids[chest] if c not in arms]
    if not others:
        return None
    path = t.path(max(others, key=lambda c: (t.bone(chest, c) + t.reach[c], -c)))
    for j in path[:-1]:
        if len(t.kids[j]) >= 2:
            return j
    last = path[-1]
    return path[-2] if len(path) > 1 and _END_NAME.search(t.names[last]) else last


def _side_names(t: _Tree, a: int, b: int) -> int:
    """+1 if joint ``a``'s name marks the left side and ``b``'s the right, -1 the other way,
    0 if the names do not tell."""
    from pipeline.clips.bonemaps import _side

    sa, sb = _side(t.names[a]), _side(t.names[b])
    return 1 if (sa, sb) == ("L", "R") else -1 if (sa, sb) == ("R", "L") else 0


ROLES = {True: ("UpperLeg", "LowerLeg", "Foot"), False: ("UpperArm", "LowerArm", "Hand")}


def guess_humanoid(names, parents, rest_pos, *, tips=(), known: dict[str, str] | None = None
                   ) -> TopologyGuess:
    """Guess rig bone -> joint for a humanoid skeleton (see the module docstring).

    names/parents (N,), rest_pos (N, 3) world rest positions (any frame and unit); tips:
    (joint index, (3,) rest position) of End Sites; known: rig bone -> joint already mapped
    by name (kept fixed where it fits).
    """
    t = _Tree(names, parents, rest_pos, tips)
    known = {r: names.index(s) for r, s in (known or {}).items() if s in names}
    pairs = _pairs(t)
    if len(pairs) < 2:
        return TopologyGuess({}, (), (f"found {len(pairs)} pair(s) of limbs (a humanoid has "
                                      "two: legs and arms)",))
    p, q = pairs[:2]
    legs, arms = (p, q) if _pointing_away(t, p, q[0]) <= _pointing_away(t, q, p[0]) else (q, p)
    hips = legs[0] if t.inside(arms[0], legs[0]) else _lca(t, legs[0], arms[0])
    chest = arms[0]
    out = {"Hips": hips, "Spine": chest}
    notes = [(("Hips",), f"Hips: {t.names[hips]} (the legs hang from it)"),
             (("Spine",), f"Spine: {t.names[chest]} (the chest: the arms hang from it)")]
    problems = []
    up = t.pos[chest] - t.pos[hips]
    decoded = {}
    for pair, leg in ((legs, True), (arms, False)):
        for limb in pair[1:]:
            fixed = {k: known[f"{s}{role}"] for k, role in enumerate(ROLES[leg])
                     for s in ("Left", "Right") if f"{s}{role}" in known
                     and t.inside(known[f"{s}{role}"], limb)}
            decoded[limb] = _decode_limb(t, pair[0], limb, fixed, leg)
    left, how = _left_axis(t, legs, decoded, up)
    notes.append((tuple(f"{s}{r}" for s in ("Left", "Right") for r in ROLES[True] + ROLES[False]),
                  f"sides: {how}"))
    for pair, leg in ((legs, True), (arms, False)):
        a, b = pair[1:]
        d = float((_where(t, a, decoded) - _where(t, b, decoded)) @ left) if left is not None \
            else 0.0
        order = np.sign(d) if abs(d) > 1e-3 * t.size else _side_names(t, a, b)
        if order == 0:
            problems.append(f"cannot tell the left {'leg' if leg else 'arm'} from the right")
            continue
        for side, limb in zip(("Left", "Right"), (a, b) if order > 0 else (b, a)):
            joints = decoded[limb]
            if joints is None:
                problems.append(f"{side} {'leg' if leg else 'arm'} ({t.names[limb]}): no "
                                "three joints along it fit an upper, a lower bone and an end")
                continue
            for role, j in zip(ROLES[leg], joints):
                out[f"{side}{role}"] = j
            notes.append((tuple(f"{side}{role}" for role in ROLES[leg]),
                          f"{side} {'leg' if leg else 'arm'}: "
                          + ", ".join(t.names[j] for j in joints)))
    head = _head(t, chest, arms[1:])
    if head is None:
        problems.append("no head: the chest carries only the arms")
    else:
        out["Head"] = head
        notes.append((("Head",), f"Head: {t.names[head]}"))
    return TopologyGuess({r: t.names[j] for r, j in out.items()}, tuple(notes), tuple(problems))


def _where(t: _Tree, limb: int, decoded) -> np.ndarray:
    """A limb's mean position: of its three joints when found, else of its main path."""
    joints = decoded.get(limb) or t.path(limb)
    return t.pos[list(joints)].mean(axis=0)


def _left_axis(t: _Tree, legs, decoded, up) -> tuple[np.ndarray | None, str]:
    """The left direction (rest frame) and how it was found."""
    up = up / (np.linalg.norm(up) + 1e-12)
    fwd = []
    for limb in legs[1:]:
        joints = decoded.get(limb)
        if joints is None:
            continue
        path = t.path(limb)
        k = path.index(joints[2])
        nxt = t.pos[path[k + 1]] if k + 1 < len(path) else t.tips.get(path[k])
        if nxt is not None:
            d = nxt - t.pos[joints[2]]
            fwd.append(d - (d @ up) * up)
    if fwd and np.linalg.norm(np.mean(fwd, axis=0)) > 1e-3 * t.size:
        return (np.cross(up, np.mean(fwd, axis=0)),
                "from the rest pose (left = up x the feet's direction)")
    if _side_names(t, *legs[1:]):
        return None, "from the joints' side markers (the feet do not show forward)"
    return np.array([1.0, 0.0, 0.0]), "left = +X (glTF's, Blender's and BVH's convention; " \
                                      "the feet do not show forward and the names no side)"
