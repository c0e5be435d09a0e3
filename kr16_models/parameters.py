"""Dynamic parameter sets: physical-consistency checks, payloads, parameter files.

A parameter set is an array of shape (n, 14), one row per link, columns
``XX XY XZ YY YZ ZZ MX MY MZ M Ia Fc_pos Fc_neg Fv`` (see :mod:`kr16_models.model`).
"""

from __future__ import annotations

import numpy as np

from . import validation
from .model import PARAMETER_NAMES, PARAMETERS_PER_LINK


def real_array(value, name) -> np.ndarray:
    """A float64 copy of ``value``; TypeError/ValueError naming ``name`` if it is not real
    (see :func:`kr16_models.validation.array`; NaN and inf are left to the caller)."""
    return np.array(validation.array(value, name, finite=False), dtype=float)


#: Shapes of one link's row: its 10 inertial parameters, or the whole row of 13.
ROW_SHAPES = [(10,), (PARAMETERS_PER_LINK,)]


def _row(row) -> np.ndarray:
    return validation.array(row, "row", ROW_SHAPES)


def inertia_about_com(row) -> np.ndarray:
    """I_G = I_O - (|MS|^2 E - MS MS^T) / M for one link's parameter row (M > 0)."""
    row = _row(row)
    if not row[9] > 0:
        raise ValueError(f"row: the inertia about the centre of mass needs a mass M > 0, got "
                         f"{row[9]}")
    XX, XY, XZ, YY, YZ, ZZ, MX, MY, MZ, M = row[:10]
    I_O = np.array([[XX, XY, XZ], [XY, YY, YZ], [XZ, YZ, ZZ]])
    ms = np.array([MX, MY, MZ])
    return I_O - (ms @ ms * np.eye(3) - np.outer(ms, ms)) / M


def consistency_problem(row) -> str | None:
    """Why one link's inertial parameters (XX..M, the first 10 of a row) are not physical, or
    None.

    A link is physical when its inertia about the centre of mass is positive semi-definite and
    satisfies the triangle inequality (each principal moment at most the sum of the other two);
    a massless link carries no first moments and its tensor (a rotor whose mass does not
    matter) satisfies the same conditions. Semi-definite admits point masses and zero inertias
    (the textbook 2R, roboticstoolbox's UR5 data): kinematics, inverse dynamics and gravity
    need nothing more, and the forward dynamics reports a singular M(q) where one results.
    """
    row = _row(row)
    M = row[9]
    if M < 0:
        return f"mass M must be >= 0, got {M}"
    if M == 0:
        if np.any(np.asarray(row[6:9]) != 0):
            return "a massless link (M = 0) must have zero first moments MX, MY, MZ"
        tensor = np.array([[row[0], row[1], row[2]], [row[1], row[3], row[4]],
                           [row[2], row[4], row[5]]])
    else:
        tensor = inertia_about_com(row)
    moments = np.linalg.eigvalsh(tensor)
    # Decisions are made relative to the size of the given tensor, so that rounding (a point
    # mass has I_G = 0 up to 1e-17 of its moments about the origin) never decides.
    XX, XY, XZ, YY, YZ, ZZ = row[:6]
    scale = max(abs(XX) + abs(YY) + abs(ZZ), float(np.abs(moments).max()), 1e-300)
    margin = 1e-12 * scale
    if moments[0] < -margin:
        return ("inertia about the centre of mass is not positive semi-definite "
                f"(principal moments {moments.tolist()})")
    if 2 * moments.max() > moments.sum() + margin:
        return ("inertia about the centre of mass violates the triangle inequality "
                f"(principal moments {moments.tolist()})")
    return None


def check(parameters, n: int, name: str = "parameters") -> np.ndarray:
    """Validate a parameter set; return it as a C-contiguous (n, 14) float64 array.

    Raises ValueError naming the link and the parameter at fault: wrong length, non-finite,
    negative mass, rotor inertia or friction, inertia about the centre of mass not positive
    semi-definite or violating the triangle inequality.
    """
    name = validation.text(name, "name")
    n = validation.integer(n, "n", minimum=1)
    array = real_array(parameters, name)
    if array.size != n * PARAMETERS_PER_LINK:
        raise ValueError(f"{name}: expected {n} x {PARAMETERS_PER_LINK} = "
                         f"{n * PARAMETERS_PER_LINK} numbers, got shape {array.shape}")
    array = np.ascontiguousarray(array.reshape(n, PARAMETERS_PER_LINK))
    if not np.all(np.isfinite(array)):
        link, column = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(f"{name}: link {link + 1} {PARAMETER_NAMES[column]} is not finite")
    for j, row in enumerate(array, start=1):
        for column in ("M", "Ia", "Fc_pos", "Fc_neg", "Fv"):
            value = row[PARAMETER_NAMES.index(column)]
            if value < 0:
                raise ValueError(f"{name}: link {j} {column} must be >= 0, got {value}")
        problem = consistency_problem(row)
        if problem:
            raise ValueError(f"{name}: link {j}: {problem}")
    return array


def add_payload(parameters, tool, mass, com, inertia=None) -> np.ndarray:
    """Parameters with a rigid payload fixed to the tool, added to the last link.

    Parameters
    ----------
    parameters : array_like, shape (n, 14)
    tool : array_like, shape (4, 4)
        Pose of the tool frame in the last DH frame.
    mass : float
        Payload mass (kg), >= 0.
    com : array_like, shape (3,)
        Payload centre of mass in the tool frame (m).
    inertia : array_like, shape (3, 3), optional
        Payload inertia about its centre of mass, tool-frame axes (kg m^2); a point mass if
        omitted.

    Notes
    -----
    With c the centre of mass and I_G the inertia in the last frame:
    M += m, MS += m c, I_O += I_G + m (|c|^2 E - c c^T) (parallel-axis theorem).
    """
    p = np.array(validation.array(parameters, "parameters", [(None, PARAMETERS_PER_LINK)]),
                 dtype=float)
    if p.shape[0] == 0:
        raise ValueError("parameters: expected at least one link, got shape "
                         f"(0, {PARAMETERS_PER_LINK})")
    mass = validation.real(mass, "mass", minimum=0.0)
    com = np.asarray(validation.vector(com, 3, "com"))
    I_G = np.zeros((3, 3)) if inertia is None else np.asarray(
        validation.array(inertia, "inertia", [(3, 3)]))
    if not np.allclose(I_G, I_G.T):
        raise ValueError(f"inertia: expected a symmetric 3x3 matrix, got {I_G.tolist()}")
    T = np.asarray(validation.transforms(tool, "tool", batch=False))
    R = T[:3, :3]
    c = R @ com + T[:3, 3]
    I_O = R @ I_G @ R.T + mass * (c @ c * np.eye(3) - np.outer(c, c))
    last = p[-1]
    last[[0, 1, 2, 3, 4, 5]] += I_O[[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]
    last[6:9] += mass * c
    last[9] += mass
    return check(p, len(p), "parameters with payload")


def load(path, n: int) -> np.ndarray:
    """Read a parameter file: TOML with one ``[[links]]`` table per link holding
    ``XX XY XZ YY YZ ZZ MX MY MZ M Ia Fc_pos Fc_neg Fv`` (the format of the robot
    descriptions): Coulomb friction as ``Fc_pos`` and ``Fc_neg``, or as one ``Fc`` for both
    directions."""
    import tomllib

    validation.path(path, "path")
    n = validation.integer(n, "n", minimum=1)
    try:
        with open(path, "rb") as stream:
            data = tomllib.load(stream)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not a valid TOML file ({error})") from None
    except UnicodeDecodeError as error:
        raise ValueError(f"{path}: not a UTF-8 text file ({error})") from None
    links = data.get("links")
    if not isinstance(links, list) or len(links) != n:
        raise ValueError(f"{path}: links: expected {n} [[links]] tables, got "
                         f"{len(links) if isinstance(links, list) else links!r}")
    rows = []
    for j, link in enumerate(links):
        if not isinstance(link, dict):
            raise ValueError(f"{path}: links[{j}]: expected a table, got {link!r}")
        link = _per_direction(link, f"{path}: links[{j}]")
        missing = [key for key in PARAMETER_NAMES if key not in link]
        if missing:
            raise ValueError(f"{path}: links[{j}]: missing {', '.join(missing)}")
        for key in PARAMETER_NAMES:
            value = link[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{path}: links[{j}].{key}: expected a number, got {value!r}")
        rows.append([link[key] for key in PARAMETER_NAMES])
    return check(rows, n, str(path))


def _per_direction(link: dict, where: str) -> dict:
    """The table with ``Fc`` (the same Coulomb friction both ways) written as ``Fc_pos`` and
    ``Fc_neg``; ValueError naming the field for ``Fc`` beside either of them, or for one of
    them alone."""
    given = [key for key in ("Fc_pos", "Fc_neg") if key in link]
    if "Fc" in link:
        if given:
            raise ValueError(f"{where}.{given[0]}: give either Fc (both directions) or both "
                             f"Fc_pos and Fc_neg, not Fc and {given[0]}")
        link = dict(link)
        link["Fc_pos"] = link["Fc_neg"] = link.pop("Fc")
    elif len(given) == 1:
        other = "Fc_neg" if given == ["Fc_pos"] else "Fc_pos"
        raise ValueError(f"{where}.{other}: missing ({given[0]} is given: Coulomb friction per "
                         "direction needs both Fc_pos and Fc_neg, or one Fc for both)")
    return link


def save(path, parameters) -> None:
    """Write a parameter file that :func:`load` reads back exactly (repr of each float)."""
    p = np.array(validation.array(parameters, "parameters",
                                  [(None, PARAMETERS_PER_LINK), (None,)]))
    if p.size == 0 or p.size % PARAMETERS_PER_LINK:
        raise ValueError(f"parameters: expected n x {PARAMETERS_PER_LINK} numbers, got shape "
                         f"{p.shape}")
    p = p.reshape(-1, PARAMETERS_PER_LINK)
    validation.path(path, "path")
    with open(path, "w", encoding="utf-8") as stream:
        for row in p:
            stream.write("[[links]]\n")
            for key, value in zip(PARAMETER_NAMES, row):
                stream.write(f"{key} = {float(value)!r}\n")
            stream.write("\n")
