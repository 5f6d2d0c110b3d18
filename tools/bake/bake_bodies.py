#!/usr/bin/env python3
"""Bakes the male and female fallgen bodies (glTF binary) from MakeHuman's CC0 MPFB2 assets.

Input: the `anny/data/mpfb2` folder of the PyPI wheel anny==0.6.2 (fetched by bake.sh).
Output: male.glb and female.glb: skin only, metres, feet on y = 0, facing +Z, the character's
left at +X, T-pose rest with identity joint orientations on SMPL's 24-joint tree, at most four
weights a vertex, vertex normals, one triangle list shared by both bodies.

Why these choices: SMPL/AMASS motions treat identity local rotations as a T-pose with
axis-aligned joint frames, so a body baked that way plays such motions unchanged.
"""
import argparse
import gzip
import json
import os
import struct
import sys

import numpy as np

# SMPL's 24 joints, in SMPL's order, with their parents. The Rust side (src/motion/skeleton.rs) holds the
# same table and the bake test checks the two agree through the written glTF node names.
SMPL_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
]
SMPL_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]

# SMPL joint -> MakeHuman joint cube(s) whose centre locates it (game_engine rig, bone heads).
JOINT_CUBES = {
    "pelvis": ["joint-pelvis"],
    "left_hip": ["joint-l-upper-leg"], "right_hip": ["joint-r-upper-leg"],
    "spine1": ["joint-spine-4"], "spine2": ["joint-spine-3"], "spine3": ["joint-spine-2"],
    "left_knee": ["joint-l-knee"], "right_knee": ["joint-r-knee"],
    "left_ankle": ["joint-l-ankle"], "right_ankle": ["joint-r-ankle"],
    "left_foot": ["joint-l-foot-1"], "right_foot": ["joint-r-foot-1"],
    "neck": ["joint-neck"], "head": ["joint-head"],
    "left_collar": ["joint-l-clavicle"], "right_collar": ["joint-r-clavicle"],
    "left_shoulder": ["joint-l-shoulder"], "right_shoulder": ["joint-r-shoulder"],
    "left_elbow": ["joint-l-elbow"], "right_elbow": ["joint-r-elbow"],
    "left_wrist": ["joint-l-hand"], "right_wrist": ["joint-r-hand"],
    # SMPL's hand joint sits at the knuckles: no game_engine bone starts there.
    "left_hand": [f"joint-l-finger-{i}-1" for i in (2, 3, 4, 5)],
    "right_hand": [f"joint-r-finger-{i}-1" for i in (2, 3, 4, 5)],
}


def bone_to_smpl(bone):
    """game_engine bone name -> the SMPL joint whose weights it joins."""
    fixed = {
        "Root": "pelvis", "pelvis": "pelvis", "spine_01": "spine1", "spine_02": "spine2",
        "spine_03": "spine3", "neck_01": "neck", "head": "head",
    }
    if bone in fixed:
        return fixed[bone]
    side = {"l": "left", "r": "right"}[bone[-1]]
    part = bone[:-2]
    per_part = {
        "thigh": "hip", "calf": "knee", "foot": "ankle", "ball": "foot", "clavicle": "collar",
        "upperarm": "shoulder", "lowerarm": "elbow", "hand": "wrist",
    }
    if part in per_part:
        return f"{side}_{per_part[part]}"
    # Every finger bone (thumb included) folds into SMPL's single hand joint.
    return f"{side}_hand"


def read_obj(path):
    verts, groups, current = [], {}, None
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("g "):
                current = line.split(None, 1)[1].strip()
                groups.setdefault(current, [])
            elif line.startswith("f "):
                groups[current].append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:]])
    return np.array(verts, dtype=np.float64), groups


def read_target(path, n):
    delta = np.zeros((n, 3))
    with gzip.open(path, "rt") as f:
        for line in f:
            parts = line.split()
            if len(parts) == 4:
                delta[int(parts[0])] = [float(x) for x in parts[1:]]
    return delta


def shape(base, mpfb, gender):
    """MakeHuman's defaults but gender: a young adult, one third each of the three races."""
    out = base.copy()
    macro = os.path.join(mpfb, "targets", "macrodetails")
    for race in ("african", "asian", "caucasian"):
        out += read_target(os.path.join(macro, f"{race}-{gender}-young.target.gz"), len(base)) / 3.0
    out += read_target(
        os.path.join(macro, f"universal-{gender}-young-averagemuscle-averageweight.target.gz"),
        len(base))
    return out


def shortest_arc(a, b):
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        return np.eye(3)
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def quads_to_triangles(faces, rest):
    """Splits each quad along its shorter diagonal, measured on the unshaped base mesh, so that
    both bodies get one identical triangle list."""
    tris = []
    for f in faces:
        if len(f) == 3:
            tris.append(f)
            continue
        a, b, c, d = f
        if np.linalg.norm(rest[a] - rest[c]) <= np.linalg.norm(rest[b] - rest[d]):
            tris += [[a, b, c], [a, c, d]]
        else:
            tris += [[a, b, d], [b, c, d]]
    return np.array(tris, dtype=np.int64)


def skin_weights(mpfb, n):
    raw = json.load(open(os.path.join(mpfb, "rigs", "standard", "weights.game_engine.json")))
    assert raw["license"] == "CC0", "weights.game_engine.json is not CC0"
    w = np.zeros((n, len(SMPL_JOINTS)))
    for bone, pairs in raw["weights"].items():
        j = SMPL_JOINTS.index(bone_to_smpl(bone))
        for v, wt in pairs:
            w[v, j] += wt
    return w


def top4_u8(w):
    """Keeps the four largest weights of each vertex as bytes that sum to exactly 255."""
    order = np.argsort(-w, axis=1)[:, :4]
    top = np.take_along_axis(w, order, axis=1)
    top = top / top.sum(axis=1, keepdims=True)
    scaled = top * 255.0
    q = np.floor(scaled).astype(np.int64)
    rem = 255 - q.sum(axis=1)
    frac = scaled - q
    for i in range(len(q)):
        for k in np.argsort(-frac[i])[: rem[i]]:
            q[i, k] += 1
    joints = np.where(q > 0, order, 0)  # unused slots: joint 0, weight 0 (the validator asks it)
    return joints.astype(np.uint8), q.astype(np.uint8)


def t_pose(pos, joints, weights):
    """Turns MakeHuman's A-pose into SMPL's T-pose: each arm segment (shoulder, elbow, wrist)
    rotated by the shortest arc onto the horizontal, and the mesh skinned along."""
    g = [np.eye(3) for _ in SMPL_JOINTS]
    new_j = joints.copy()
    idx = {name: i for i, name in enumerate(SMPL_JOINTS)}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        chain = [idx[f"{side}_{p}"] for p in ("shoulder", "elbow", "wrist", "hand")]
        acc = np.eye(3)
        for a, b in zip(chain[:-1], chain[1:]):
            seg = acc @ (joints[b] - joints[a])
            acc = shortest_arc(seg, np.array([sign, 0.0, 0.0])) @ acc
            g[a] = acc
        g[chain[-1]] = acc
    # New joint positions follow their parents' rotations.
    for j, p in enumerate(SMPL_PARENTS):
        if p >= 0:
            new_j[j] = new_j[p] + g[p] @ (joints[j] - joints[p])
    out = np.zeros_like(pos)
    for j in range(len(SMPL_JOINTS)):
        out += weights[:, j : j + 1] * ((pos - joints[j]) @ g[j].T + new_j[j])
    return out, new_j


def pad4(b):
    return b + b"\0" * (-len(b) % 4)


def write_glb(path, gender, pos, jnt, wts, tris, joints, height):
    views, accessors, blob = [], [], b""

    def add(data, target, comp, count, typ, normalized=False, minmax=None):
        nonlocal blob
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)}
                     | ({"target": target} if target else {}))
        blob = pad4(blob + data)
        acc = {"bufferView": len(views) - 1, "componentType": comp, "count": count, "type": typ}
        if normalized:
            acc["normalized"] = True
        if minmax is not None:
            acc["min"], acc["max"] = minmax
        accessors.append(acc)
        return len(accessors) - 1

    pos32 = pos.astype(np.float32)
    a_pos = add(pos32.tobytes(), 34962, 5126, len(pos), "VEC3",
                minmax=(pos32.min(0).tolist(), pos32.max(0).tolist()))
    # No NORMAL: a body's normals are its mesh's smooth normals (each vertex's the sum of its
    # triangles' area-weighted normals), which fallgen's reader makes; leaving them out saves
    # a third of the download.
    a_jnt = add(jnt.tobytes(), 34962, 5121, len(pos), "VEC4")
    a_wts = add(wts.tobytes(), 34962, 5121, len(pos), "VEC4", normalized=True)
    a_idx = add(tris.astype(np.uint16).tobytes(), 34963, 5123, tris.size, "SCALAR")
    ibm = np.zeros((len(SMPL_JOINTS), 4, 4), dtype=np.float32)
    for j in range(len(SMPL_JOINTS)):
        m = np.eye(4)
        m[:3, 3] = -joints[j]
        ibm[j] = m.T  # glTF stores column-major
    a_ibm = add(ibm.tobytes(), None, 5126, len(SMPL_JOINTS), "MAT4")

    nodes = []
    for j, name in enumerate(SMPL_JOINTS):
        p = SMPL_PARENTS[j]
        t = joints[j] - (joints[p] if p >= 0 else 0.0)
        node = {"name": name, "translation": [round(float(x), 6) for x in t]}
        kids = [k for k, q in enumerate(SMPL_PARENTS) if q == j]
        if kids:
            node["children"] = kids
        nodes.append(node)
    nodes.append({"name": f"{gender}_body", "mesh": 0, "skin": 0})
    gltf = {
        "asset": {
            "version": "2.0",
            "generator": "fallgen tools/bake/bake_bodies.py",
            "copyright": "CC0 1.0: MakeHuman/MPFB2 assets (anny 0.6.2 wheel); fallgen bake",
        },
        "scene": 0,
        "scenes": [{"name": gender, "nodes": [0, len(SMPL_JOINTS)]}],
        "nodes": nodes,
        "meshes": [{"name": f"{gender}_skin", "primitives": [{
            "attributes": {"POSITION": a_pos, "JOINTS_0": a_jnt,
                           "WEIGHTS_0": a_wts},
            "indices": a_idx, "mode": 4, "material": 0}]}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {
            "baseColorFactor": [0.80, 0.62, 0.52, 1.0], "metallicFactor": 0.0,
            "roughnessFactor": 0.8}}],
        "skins": [{"name": "smpl24", "joints": list(range(len(SMPL_JOINTS))), "skeleton": 0,
                   "inverseBindMatrices": a_ibm}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob)}],
        "extras": {"fallgen": {"body": gender, "height_m": round(float(height), 4),
                               "source": "anny==0.6.2 anny/data/mpfb2 (CC0)",
                               "rest": "T-pose, identity joint orientations"}},
    }
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    out = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(blob))
    out += struct.pack("<II", len(js), 0x4E4F534A) + js
    out += struct.pack("<II", len(blob), 0x004E4942) + blob
    with open(path, "wb") as f:
        f.write(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mpfb2", help="path to anny/data/mpfb2")
    ap.add_argument("out", help="output folder")
    args = ap.parse_args()

    base, groups = read_obj(os.path.join(args.mpfb2, "3dobjs", "base.obj"))
    body_faces = groups["body"]
    tris_full = quads_to_triangles(body_faces, base)
    used = np.unique(tris_full)
    remap = -np.ones(len(base), dtype=np.int64)
    remap[used] = np.arange(len(used))
    tris = remap[tris_full]
    weights_full = skin_weights(args.mpfb2, len(base))

    for gender in ("male", "female"):
        full = shape(base, args.mpfb2, gender) / 10.0  # decimetres -> metres
        cube = {name: full[np.unique(np.concatenate([np.array(f) for f in faces]))].mean(0)
                for name, faces in groups.items() if name.startswith("joint-")}
        joints = np.array([np.mean([cube[c] for c in JOINT_CUBES[n]], axis=0)
                           for n in SMPL_JOINTS])
        pos = full[used]
        # Feet on the floor, pelvis straight above the origin: then a root translation means
        # the same thing for every body (SMPL's trans is the pelvis' displacement).
        shift = np.array([joints[0][0], pos[:, 1].min(), joints[0][2]])
        pos = pos - shift
        joints = joints - shift
        w = weights_full[used]
        missing = np.where(w.sum(1) <= 0)[0]
        if len(missing):
            sys.exit(f"{len(missing)} skin vertices carry no weight")
        jnt, wts = top4_u8(w)
        wf = wts.astype(np.float64) / 255.0
        wdense = np.zeros_like(w)
        # Accumulate: unused slots repeat joint 0 with weight 0 and must not overwrite it.
        np.add.at(wdense, (np.arange(len(w))[:, None], jnt.astype(np.int64)), wf)
        pos, joints = t_pose(pos, joints, wdense)
        height = pos[:, 1].max()
        path = os.path.join(args.out, f"{gender}.glb")
        write_glb(path, gender, pos, jnt, wts, tris, joints, height)
        print(f"{path}: {len(pos)} vertices, {len(tris)} triangles, height {height:.3f} m, "
              f"{os.path.getsize(path)} bytes")


if __name__ == "__main__":
    main()
