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

__all__ = ["ShapeErrors", "extract_backbone", "load_point_cloud", "points_from_pointcloud2",
           "shape_errors", "tip_orientation"]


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


#: sensor_msgs/PointField datatypes -> numpy type characters (the ROS constants).
POINTFIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def points_from_pointcloud2(data, fields, point_step: int, width: int, height: int = 1,
                            is_bigendian: bool = False, row_step: int | None = None,
                            ) -> np.ndarray:
    """Points (M, 3) in m from the fields of a sensor_msgs/PointCloud2 (no ROS needed).

    ``data`` is the byte buffer (bytes or a uint8 array); ``fields`` a sequence of PointField
    records (objects or mappings with ``name``, ``offset``, ``datatype``); ``x``, ``y``, ``z``
    are read at their offsets within each ``point_step``-byte point, ``height`` rows of
    ``width`` points each ``row_step`` bytes long (default ``width * point_step``). Points
    with a non-finite coordinate (invalid returns of a non-dense cloud) are dropped.
    """
    def attr(f, name):
        return f[name] if isinstance(f, dict) else getattr(f, name)

    by_name = {attr(f, "name"): f for f in fields}
    missing = [c for c in ("x", "y", "z") if c not in by_name]
    if missing:
        raise ValueError(f"fields lack {', '.join(missing)}; has {', '.join(by_name) or 'none'}")
    for name, value in (("point_step", point_step), ("width", width), ("height", height)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
    row_step = width * point_step if row_step is None else int(row_step)
    if row_step < width * point_step:
        raise ValueError(f"row_step {row_step} < width * point_step = {width * point_step}")
    buf = np.frombuffer(bytes(data) if not isinstance(data, np.ndarray) else data.tobytes(),
                        dtype=np.uint8)
    if buf.size < height * row_step:
        raise ValueError(f"data holds {buf.size} bytes, height * row_step needs "
                         f"{height * row_step}")
    order = ">" if is_bigendian else "<"
    formats, offsets = [], []
    for c in ("x", "y", "z"):
        f = by_name[c]
        kind = POINTFIELD_DTYPES.get(int(attr(f, "datatype")))
        if kind is None:
            raise ValueError(f"field {c} has unknown datatype {attr(f, 'datatype')!r}")
        off = int(attr(f, "offset"))
        if off < 0 or off + np.dtype(kind).itemsize > point_step:
            raise ValueError(f"field {c} at offset {off} does not fit in point_step "
                             f"{point_step}")
        formats.append(order + kind)
        offsets.append(off)
    if width * height == 0:
        return np.zeros((0, 3))
    dtype = np.dtype({"names": ["x", "y", "z"], "formats": formats, "offsets": offsets,
                      "itemsize": point_step})
    rows = buf[:height * row_step].reshape(height, row_step)[:, :width * point_step]
    rec = np.ascontiguousarray(rows).view(dtype).reshape(-1)
    pts = np.column_stack([rec["x"], rec["y"], rec["z"]]).astype(float)
    return pts[np.all(np.isfinite(pts), axis=1)]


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
