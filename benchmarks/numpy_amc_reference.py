#!/usr/bin/env python3
"""Baseline for bench_convert: a plain-Python AMC parse and a vectorised numpy forward
kinematics of the same trials (what a user would write without posemend).
Usage: numpy_amc_reference.py ASF AMC [ASF AMC ...]; prints one JSON line with frames/s."""
import json
import sys
import time

import numpy as np


def parse_asf(path):
    bones, hierarchy, section, cur = {}, [], None, None
    length_unit = 1.0
    for line in open(path):
        t = line.split()
        if not t or t[0].startswith('#'):
            continue
        if t[0].startswith(':'):
            section = t[0]
            continue
        if section == ':units' and t[0] == 'length':
            length_unit = float(t[1])
        elif section == ':bonedata':
            if t[0] == 'begin':
                cur = {'dof': [], 'axis': np.zeros(3)}
            elif t[0] == 'end':
                bones[cur['name']] = cur
            elif t[0] == 'name':
                cur['name'] = t[1]
            elif t[0] == 'direction':
                cur['dir'] = np.array([float(x) for x in t[1:4]])
            elif t[0] == 'length':
                cur['len'] = float(t[1])
            elif t[0] == 'axis':
                cur['axis'] = np.radians([float(x) for x in t[1:4]])
            elif t[0] == 'dof':
                cur['dof'] = t[1:]
        elif section == ':hierarchy' and t[0] not in ('begin', 'end'):
            hierarchy.append((t[0], t[1:]))
    return bones, hierarchy, 0.0254 / length_unit


def rot(axis, a):
    """Stack of rotations about one axis, a: (N,) radians -> (N,3,3)."""
    c, s = np.cos(a), np.sin(a)
    r = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    r[:, axis, axis] = 1
    r[:, i, i] = c
    r[:, j, j] = c
    sign = -1 if axis == 1 else 1
    r[:, i, j] = -s * sign
    r[:, j, i] = s * sign
    return r


def euler_xyz(ax):
    return rot(2, ax[2:3])[0] @ rot(1, ax[1:2])[0] @ rot(0, ax[0:1])[0]


def parse_amc(path):
    frames, cur = [], None
    for line in open(path):
        t = line.split()
        if not t or t[0].startswith('#') or t[0].startswith(':'):
            continue
        if t[0].isdigit():
            cur = {}
            frames.append(cur)
        else:
            cur[t[0]] = [float(x) for x in t[1:]]
    return frames


def fk(bones, hierarchy, unit, frames):
    n = len(frames)
    root = np.radians(np.array([f['root'][3:6] for f in frames]))
    pos = {'root': np.array([f['root'][0:3] for f in frames]) * unit}
    glob = {'root': rot(2, root[:, 2]) @ rot(1, root[:, 1]) @ rot(0, root[:, 0])}
    children = dict(hierarchy)
    order, stack = [], ['root']
    while stack:
        p = stack.pop()
        for c in children.get(p, []):
            order.append((p, c))
            stack.append(c)
    for p, c in order:
        b = bones[c]
        C = euler_xyz(b['axis'])
        R = np.broadcast_to(np.eye(3), (n, 3, 3))
        vals = np.radians(np.array([frames[k].get(c, [0] * len(b['dof'])) for k in range(n)])) if b['dof'] else None
        for k, d in enumerate(b['dof']):
            R = rot('xyz'.index(d[1]), vals[:, k]) @ R
        glob[c] = glob[p] @ (C @ R @ C.T)
        pos[c] = pos[p] + glob[c] @ (b['dir'] * b['len'] * unit)
    return pos


def main():
    args = sys.argv[1:]
    frames_total, parse_s, fk_s = 0, 0.0, 0.0
    for asf, amc in zip(args[0::2], args[1::2]):
        bones, hier, unit = parse_asf(asf)
        t0 = time.perf_counter()
        frames = parse_amc(amc)
        t1 = time.perf_counter()
        fk(bones, hier, unit, frames)
        t2 = time.perf_counter()
        frames_total += len(frames)
        parse_s += t1 - t0
        fk_s += t2 - t1
    print(json.dumps({'frames': frames_total, 'parse_frames_per_s': frames_total / parse_s,
                      'fk_frames_per_s': frames_total / fk_s,
                      'end_to_end_frames_per_s': frames_total / (parse_s + fk_s)}))


if __name__ == '__main__':
    main()
