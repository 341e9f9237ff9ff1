"""URDF arms: resolving ``package://`` references, parsing the root -> tip chain with Pinocchio.

The chain's reading is shared with MJCF arms (:mod:`mac.describe.mjcf`): Pinocchio parses
either format into one model, reduced to the root -> tip chain here; `fmt` ("urdf" or
"mjcf") names the key in messages and picks the parser and the format's own checks."""
from __future__ import annotations

import contextlib
import difflib
import os
import sys
import sysconfig
import tempfile
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import numpy as np

from ..schema import MAX_LENGTH, MAX_MASS
from .text import _clip, _join, _num, _show
from .data import _clean, Joint
from .reader import _Reader, check_inertia


def _site_share() -> list[Path]:
    """Share folders of cmeel-packaged data (example-robot-data installs there)."""
    out = []
    # this interpreter's site folders, then every site folder on sys.path (a venv made with
    # --system-site-packages sees the base installation's packages, and their data)
    sites = [sysconfig.get_paths()[k] for k in ("purelib", "platlib")]
    sites += [e for e in sys.path if e.endswith(("site-packages", "dist-packages"))]
    for site in sites:
        p = Path(site) / "cmeel.prefix" / "share"
        if p.is_dir() and p not in out:
            out.append(p)
    return out


def resolve_urdf(uri: str, base_dir: Path) -> Path:
    """Resolve a URDF reference the way ROS tools do.

    Parameters
    ----------
    uri : str
        A path (relative to `base_dir`), ``file://`` URI or ``package://PKG/REL`` URI.  A
        package is looked up in the installed example-robot-data share folder, then in every
        entry of ``ROS_PACKAGE_PATH`` (the entry itself, ``ENTRY/PKG``, or a folder named
        PKG holding a ``package.xml`` below the entry).
    base_dir : Path
        Folder of the system file.

    Returns
    -------
    Path
        Existing file.

    Raises
    ------
    FileNotFoundError
        With the places that were searched.
    """
    if uri.startswith("file://"):
        uri = uri[len("file://"):]
    if not uri.startswith("package://"):
        try:
            p = (base_dir / uri).resolve()
        except RuntimeError as exc:  # Python 3.11's resolve() on a symbolic-link loop
            raise FileNotFoundError(f"{base_dir / uri}: {exc}") from None
        if not p.is_file():
            raise FileNotFoundError(f"no file {p}")
        return p
    pkg, _, rel = uri[len("package://"):].partition("/")
    roots: list[Path] = [s / pkg for s in _site_share()]
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        e = Path(entry)
        roots += [e] if e.name == pkg else [e / pkg]
        if e.is_dir():
            for dirpath, dirnames, filenames in os.walk(e):
                if Path(dirpath).name == pkg and "package.xml" in filenames:
                    roots.append(Path(dirpath))
                    break
                dirnames[:] = [d for d in dirnames if not d.startswith(".")]
    for r in roots:
        if (r / rel).is_file():
            return (r / rel).resolve()
    raise FileNotFoundError(f"package '{pkg}' with '{rel}' not found in "
                            f"{', '.join(str(r) for r in roots) or 'no package folders'} "
                            "(install example-robot-data or set ROS_PACKAGE_PATH)")


_PIN_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _pin_joint_kind(jm) -> tuple[str, np.ndarray] | None:
    """Pinocchio joint model -> ('revolute'|'prismatic', axis), None if unsupported."""
    name = jm.shortname()
    for prefix, kind in (("JointModelRUB", "revolute"), ("JointModelR", "revolute"),
                         ("JointModelP", "prismatic")):
        tail = name[len(prefix):]
        if name.startswith(prefix) and tail in _PIN_AXES:
            return kind, np.array(_PIN_AXES[tail])
    if name in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return "revolute", np.array(jm.extract().axis, dtype=float)
    if name == "JointModelPrismaticUnaligned":
        return "prismatic", np.array(jm.extract().axis, dtype=float)
    return None


_CHAIN_MODELS: dict = {}  # (format, file, mtime, size, tip, root) -> a parsed chain (copied out)

#: per format: what it calls its file and its supported joints, for messages
FORMATS = {"urdf": ("URDF", "revolute, continuous, prismatic (and fixed, merged into the parent)"),
           "mjcf": ("MJCF", "hinge, slide (and bodies without joints, merged into the parent)")}


def urdf_chain_model(path: Path, tip: str, root: str | None, fail, fmt: str = "urdf") -> tuple[Any, int, Any]:
    """Parse a URDF (or, with `fmt` "mjcf", an MJCF file) with Pinocchio and keep only the
    root -> tip chain.

    A chain parsed before from the same file (path, size and modification time unchanged)
    is copied from memory: plants are built once per closed loop, thousands of times in a
    campaign, and the parse is most of their cost (about 3 ms for the UR5).

    Parameters
    ----------
    path : Path
    tip, root : str
        Frame names (links or joints; an MJCF file's bodies, joints or sites); `root` None
        means the file's root.
    fail : callable
        ``fail(key, message)`` -> exception to raise.
    fmt : {"urdf", "mjcf"}
        The file's format: Pinocchio's ``buildModelFromUrdf`` or ``buildModelFromMJCF``.

    Returns
    -------
    model : pinocchio.Model
        Reduced model whose joints are exactly the chain, others locked at their neutral
        position (zero).
    tip_frame : int
        Frame id of `tip` in the reduced model.
    root_placement : pinocchio.SE3
        Pose of the root frame in the reduced model's universe (constant).
    """
    import pinocchio as pin
    try:
        st = os.stat(path)
        key = (fmt, str(Path(path).resolve()), st.st_mtime_ns, st.st_size, tip, root)
    except OSError:
        key = None
    if key is not None and key in _CHAIN_MODELS:
        model, tip_id, root_M = _CHAIN_MODELS[key]
        return pin.Model(model), tip_id, pin.SE3(root_M)
    out = _parse_chain(path, tip, root, fail, fmt)
    if key is not None:
        if len(_CHAIN_MODELS) >= 32:
            _CHAIN_MODELS.clear()
        _CHAIN_MODELS[key] = (pin.Model(out[0]), out[1], pin.SE3(out[2]))
    return out


def _parse_chain(path: Path, tip: str, root: str | None, fail, fmt: str) -> tuple[Any, int, Any]:
    import pinocchio as pin
    captured: list[str] = []
    build = pin.buildModelFromUrdf if fmt == "urdf" else pin.buildModelFromMJCF
    try:
        with _stderr_captured(captured):  # urdfdom prints its errors on fd 2 itself
            full = build(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        # urdfdom's lines on fd 2, or Pinocchio's exception: its message, without the C++
        # function and line (``In ...``, ``at line: ...``, ``message:``) that come with it
        said = "; ".join(ln.strip() for ln in ("".join(captured) or str(exc)).splitlines()
                         if ln.strip() and not ln.strip().startswith(("at line", "In ", "message:")))
        raise fail(fmt, f"Pinocchio could not parse {path.name}: "
                        f"{_clip(said or str(exc), 200)}") from None
    ids = {}
    names = sorted({f.name for f in full.frames})
    for key, frame in (("tip", tip), ("root", root)):
        if frame is None:
            continue
        ids[key] = _frame_id(full, frame)
        if ids[key] is None:
            near = difflib.get_close_matches(frame, names, n=3)
            raise fail(key, f"frame '{frame}' is not in {path.name}"
                            + (f" (close: {', '.join(near)})" if near else ""))
    if root is not None and ids["root"] not in _frame_ancestors(full, ids["tip"]):
        raise fail("tip", f"frame '{tip}' is not below root '{root}' in {path.name}; expected a "
                          "tip on a chain that starts at the root")

    def ancestors(j: int) -> list[int]:
        out = []
        while j > 0:
            out.append(j)
            j = full.parents[j]
        return out

    tip_joint = full.frames[ids["tip"]].parentJoint
    root_joint = full.frames[ids["root"]].parentJoint if root else 0
    above_root = set(ancestors(root_joint))
    chain = [j for j in reversed(ancestors(tip_joint)) if j not in above_root]
    if not chain:
        raise fail("tip", f"no moving joint between root '{root or full.names[0]}' and tip '{tip}'")
    for j in chain:
        if _pin_joint_kind(full.joints[j]) is None:
            raise fail(fmt, f"joint '{full.names[j]}' of {path.name} is of type "
                            f"{full.joints[j].shortname()}; supported: {FORMATS[fmt][1]}")
    on_chain = {full.names[j] for j in chain}
    if fmt == "mjcf":  # what Pinocchio's model does not say, from MuJoCo's own reading
        from .mjcf import check_mjcf

        check_mjcf(path, full, chain, fail)
    for follower, leader in (_urdf_mimics(path) if fmt == "urdf" else {}).items():
        # Pinocchio reads a mimic joint as an independent one; mac does not model the coupling
        if follower in on_chain or leader in on_chain:
            what = ("is on the root -> tip chain" if follower in on_chain else
                    f"is off the chain, where it would be held at zero while '{leader}' moves")
            raise fail("urdf", f"joint '{follower}' of {path.name} mimics '{leader}' and {what}; "
                               "mimic joints are not modelled (expected independent joints: "
                               "choose a tip before the coupled joints)")
    lock = [j for j in range(1, full.njoints) if j not in chain]
    _rename_shared_joint_names(full, lock)
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    root_M = data.oMf[_frame_id(model, root)] if root else pin.SE3.Identity()
    return model, _frame_id(model, tip), root_M


@contextlib.contextmanager
def _stderr_captured(into: list[str]) -> Iterator[None]:
    """Point file descriptor 2 at a temporary file while the block runs (C++ libraries write
    there directly, ahead of mac's one-line message); append what was written to `into`."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no fd 2 to redirect
        yield
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            into.append(tmp.read(1 << 16).decode("utf-8", "replace"))


def _frame_id(model: Any, name: str) -> int | None:
    """Id of frame `name`, by name and type: a link (BODY frame) first, then a joint, fixed
    joint or other frame, since a URDF may give a link and a joint one name (SO-100's
    'gripper'), where Pinocchio's getFrameId(name) refuses to choose."""
    import pinocchio as pin
    T = pin.FrameType
    for kind in (T.BODY, T.JOINT, T.FIXED_JOINT, T.OP_FRAME, T.SENSOR):
        if model.existFrame(name, kind):
            return int(model.getFrameId(name, kind))
    return None


def _rename_shared_joint_names(model: Any, joints: Iterable[int]) -> None:
    """Give the `joints` whose name a link shares a name of their own (``NAME#joint``), in
    place: buildReducedModel looks locked joints up by name alone and fails on SO-100's
    'gripper' (a link and a joint).  Only locked joints are renamed; chain joints keep theirs."""
    import pinocchio as pin
    taken = {f.name for f in model.frames}
    for j in joints:
        name = model.names[j]
        if sum(f.name == name for f in model.frames) < 2:
            continue
        new = f"{name}#joint"
        while new in taken:
            new += "#"
        taken.add(new)
        fid = model.getFrameId(name, pin.FrameType.JOINT)
        frame = model.frames[fid]
        frame.name = new
        model.frames[fid] = frame
        model.names[j] = new


def _frame_ancestors(model: Any, fid: int) -> set[int]:
    """`fid` and every frame above it in the frame tree (parentFrame) up to the universe."""
    out = {fid}
    while fid != 0 and len(out) <= model.nframes:
        fid = int(model.frames[fid].parentFrame)
        out.add(fid)
    return out


#: The largest URDF or MJCF file read (bytes): Pinocchio and the mimic-joint scan parse a
#: file whole.
MAX_URDF_BYTES = 16 << 20


def _urdf_mimics(path: Path) -> dict[str, str]:
    """Mimic joints of a URDF: follower name -> leader name (empty if the XML is unreadable,
    which Pinocchio has already accepted or refused)."""
    import xml.etree.ElementTree as ET
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError, ValueError):
        return {}
    return {str(j.get("name")): str(m.get("joint")) for j in root.iter("joint")
            for m in j.findall("mimic")}


def _urdf_joints(rd: _Reader, node: Mapping, key: str, base_dir: Path, base: np.ndarray,
                 tool: np.ndarray, fmt: str = "urdf") -> tuple[list[Joint], np.ndarray, Path]:
    """The joints of ``arms[].urdf`` (or, `fmt` "mjcf", ``arms[].mjcf``), the tip frame in the
    last joint frame (the tool included) and the file's path."""
    what = FORMATS[fmt][0]
    try:
        path = resolve_urdf(str(node[fmt]), base_dir)
        size = path.stat().st_size
    except (FileNotFoundError, ValueError, OSError, RuntimeError) as exc:
        raise rd.fail(_join(key, fmt), f"expected an existing {what} file; {_clip(str(exc), 300)}") from None
    if size > MAX_URDF_BYTES:
        raise rd.fail(_join(key, fmt), f"expected a {what} file of at most {MAX_URDF_BYTES} bytes "
                      f"(the largest of example-robot-data has 0.2 MB); {path.name} has {size} bytes")
    tip, root = node.get("tip"), node.get("root")
    if not isinstance(tip, str):
        raise rd.fail(_join(key, "tip"), f"expected the name of the tip frame; got {_show(tip)}")
    if root is not None and not isinstance(root, str):
        raise rd.fail(_join(key, "root"), f"expected a frame name; got {_show(root)}")
    model, tip_id, root_M = urdf_chain_model(
        path, tip, root, lambda k, msg: rd.fail(_join(key, k), msg), fmt)
    to_root = base @ np.linalg.inv(root_M.homogeneous)
    joints = []
    for j in range(1, model.njoints):
        if model.parents[j] != j - 1:
            raise rd.fail(_join(key, fmt), "the root -> tip chain is not serial")
        kind, axis = _pin_joint_kind(model.joints[j])
        inertia = model.inertias[j]
        jk = _join(key, f"{fmt}<{model.names[j]}>")
        if not np.isfinite(axis).all() or np.linalg.norm(axis) < 1e-9:
            raise rd.fail(jk, f"expected a non-zero axis for joint '{model.names[j]}'; got "
                              f"{_num(axis[0])} {_num(axis[1])} {_num(axis[2])}")
        if not 0 < inertia.mass <= MAX_MASS:
            raise rd.fail(jk, f"expected a mass in (0, {_num(MAX_MASS)}] kg for the body of joint "
                              f"'{model.names[j]}'; got {_num(inertia.mass)} kg")
        if np.abs(np.array(inertia.lever)).max() > MAX_LENGTH:
            raise rd.fail(jk, f"expected a centre of mass within {_num(MAX_LENGTH)} m for the "
                              f"body of joint '{model.names[j]}'")
        check_inertia(np.array(inertia.inertia), lambda what: rd.fail(jk, what), physical=rd.physical)
        placement = model.jointPlacements[j].homogeneous
        if not np.isfinite(placement).all() or np.abs(placement[:3, 3]).max() > MAX_LENGTH:
            raise rd.fail(jk, f"expected a joint origin within {_num(MAX_LENGTH)} m of its parent")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        iq = model.idx_qs[j]
        qlim = (float(lo[iq]), float(hi[iq])) if model.nqs[j] == 1 else None
        motor = {"tau_max": float(model.effortLimit[model.idx_vs[j]])}
        joints.append(Joint(name=model.names[j], kind=kind, axis=_clean(axis / np.linalg.norm(axis)),
                            placement=_clean(to_root @ placement if j == 1 else placement),
                            mass=float(inertia.mass), com=np.array(inertia.lever),
                            inertia=np.array(inertia.inertia), qlim=qlim, motor=motor,
                            armature=float(model.armature[model.idx_vs[j]])))
    f = model.frames[tip_id]
    if f.parentJoint != model.njoints - 1:
        raise rd.fail(_join(key, "tip"), f"frame '{tip}' is not on the last joint of the chain")
    return joints, _clean(f.placement.homogeneous @ tool), path
