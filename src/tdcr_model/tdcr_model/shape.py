"""Backbone extraction from point clouds and the paper's shape error metrics (Sec. II.C, III.C).

Extraction (the paper's method, after its ref. [33]): starting at the base, select the points
of the cloud within a circle of radius L/N around the current node, step by L/N from the node
towards their mean, remove the visited points, and repeat until N nodes are found. Input: an
(M, 2) or (M, 3) array in the base frame (m); a z column is ignored (planar robot).
Loaders for CSV / NumPy / ASCII PLY files are provided.

Metrics (Sec. III.C): tip position error (distance between the last nodes), shape error (mean
distance between corresponding nodes), tip orientation error (difference of the angles of the
least-squares lines through the last five nodes, measured from y0 like theta).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ShapeErrors", "extract_backbone", "load_point_cloud", "shape_errors",
           "tip_orientation"]


def load_point_cloud(path) -> np.ndarray:
    """Points (M, 2 or 3) in m from ``.npy``, ``.csv``/``.txt`` (x, y[, z] per line; a header
    line is skipped) or an ASCII ``.ply`` (vertex x y z)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        pts = np.load(path)
    elif suffix in (".csv", ".txt"):
        text = path.read_text().strip().splitlines()
        rows = []
        for line in text:
            parts = [p for p in line.replace(",", " ").replace(";", " ").split() if p]
            try:
                rows.append([float(p) for p in parts])
            except ValueError:
                if rows:
                    raise ValueError(f"{path}: cannot parse line {line!r}") from None
                continue  # header
        pts = np.array(rows, dtype=float)
    elif suffix == ".ply":
        pts = _read_ascii_ply(path)
    else:
        raise ValueError(f"{path}: unknown point cloud format {suffix!r} (npy, csv, txt, ply)")
    pts = np.asarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2:
        raise ValueError(f"{path}: expected (M, 2) or (M, 3) points, got shape {pts.shape}")
    return pts


def _read_ascii_ply(path: Path) -> np.ndarray:
    lines = path.read_text().splitlines()
    if not lines or lines[0].strip() != "ply":
        raise ValueError(f"{path}: not a PLY file")
    count, props, start = 0, [], None
    for k, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        if words[0] == "format" and words[1] != "ascii":
            raise ValueError(f"{path}: only ASCII PLY is supported, got {words[1]}")
        if words[:2] == ["element", "vertex"]:
            count = int(words[2])
        elif words[0] == "property" and count and start is None:
            props.append(words[-1])
        elif words[0] == "end_header":
            start = k + 1
            break
    if start is None:
        raise ValueError(f"{path}: no end_header")
    cols = [props.index(c) for c in ("x", "y", "z") if c in props]
    data = np.array([[float(v) for v in lines[start + i].split()] for i in range(count)])
    return data[:, cols]


def extract_backbone(points, length_m: float, num_nodes: int,
                     base=(0.0, 0.0)) -> np.ndarray:
    """The paper's backbone extraction: ``num_nodes`` nodes after the base, (N + 1, 2) array.

    Raises ValueError when the cloud ends before N nodes are found (an empty circle).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] < 2 or pts.shape[0] == 0:
        raise ValueError("points must be a non-empty (M, 2) or (M, 3) array")
    if not np.all(np.isfinite(pts[:, :2])):
        raise ValueError("points must be finite")
    if not (math.isfinite(length_m) and length_m > 0):
        raise ValueError(f"length_m must be > 0, got {length_m!r}")
    if not isinstance(num_nodes, int) or num_nodes < 1:
        raise ValueError(f"num_nodes must be an integer >= 1, got {num_nodes!r}")
    step = length_m / num_nodes
    remaining = pts[:, :2].copy()
    nodes = [np.asarray(base, dtype=float)]
    for k in range(num_nodes):
        cur = nodes[-1]
        d = np.linalg.norm(remaining - cur, axis=1)
        inside = d <= step
        if not np.any(inside):
            raise ValueError(f"no points within L/N = {step:.4g} m of node {k}: the cloud ends "
                             f"after {k} of {num_nodes} nodes")
        mean = remaining[inside].mean(axis=0)
        direction = mean - cur
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            raise ValueError(f"points around node {k} are centred on it: no direction")
        nodes.append(cur + step * direction / norm)
        remaining = remaining[~inside]
    return np.array(nodes)


def tip_orientation(nodes, count: int = 5) -> float:
    """Angle (rad, from y0, counterclockwise like theta) of the least-squares line through the
    last ``count`` nodes, oriented from base to tip."""
    p = np.asarray(nodes, dtype=float)[-count:, :2]
    if p.shape[0] < 2:
        raise ValueError("need at least two nodes")
    c = p - p.mean(axis=0)
    _, _, vt = np.linalg.svd(c)
    d = vt[0]
    if d @ (p[-1] - p[0]) < 0:
        d = -d
    return math.atan2(-d[0], d[1])  # y_b = [-sin theta, cos theta]


@dataclass(frozen=True)
class ShapeErrors:
    """Errors between a measured and a computed backbone with corresponding nodes: ``tip_m``
    (distance of the last nodes), ``shape_m`` (mean node distance), ``orientation_rad``
    (difference of the tip orientations, wrapped to (-pi, pi])."""

    tip_m: float
    shape_m: float
    orientation_rad: float


def shape_errors(measured, computed, orientation_nodes: int = 5) -> ShapeErrors:
    a = np.asarray(measured, dtype=float)[:, :2]
    b = np.asarray(computed, dtype=float)[:, :2]
    if a.shape != b.shape:
        raise ValueError(f"node arrays differ in shape: {a.shape} vs {b.shape}")
    dist = np.linalg.norm(a - b, axis=1)
    dth = tip_orientation(a, orientation_nodes) - tip_orientation(b, orientation_nodes)
    dth = (dth + math.pi) % (2 * math.pi) - math.pi
    return ShapeErrors(float(dist[-1]), float(dist.mean()), float(dth))
