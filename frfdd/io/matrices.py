"""Mass, stiffness and damping matrices from other FE codes: Matrix Market, MATLAB ``.mat``, ``.npz``.

A :class:`MatrixModel` is a system given by its matrices (and, optionally, its element
contributions with names and tags).  It offers the model interface the rest of frfdd uses —
``assemble(stiffness_factors=, mass_factors=, removed=)``, ``group(tag)``, ``element_id(name)``,
``element_matrices(id)`` — so imported matrices work with updating (group scaling) and with
catalogues of element-group scenarios just like a :class:`frfdd.fe.Model`.

File layouts:

* ``.npz``: arrays ``K``, ``M`` (dense), optional ``C``, ``dofs`` (labels ``"node:comp"``);
  optional elements ``element_names``, ``element_tags`` (``;``-separated), and per element ``k``
  ``element_dofs_k`` (labels), ``element_K_k``, ``element_M_k``; optional ``rest_K``, ``rest_M``
  (dense, the part of K and M outside the listed elements; zero when left out).  Arrays of Python
  objects (pickles) are refused;
* ``.mat``: variables ``K``, ``M`` (dense or sparse), optional ``C``, and ``dofs`` (a cell or
  char array of labels), or the DOF table given separately;
* Matrix Market: one ``.mtx`` file per matrix, with a DOF table (CSV with a ``dof`` column of
  labels, or ``node`` and ``comp`` columns).

A file with element contributions is checked against itself when it is loaded
(``frfdd.io.matrix_checks.check_matrix_model``): every ``K_e`` and ``M_e`` symmetric positive
semi-definite, and ``Σ contributions + rest`` equal to K and M to ``SUM_RTOL`` (1e-9) of their
largest entry.  Every refusal is a :class:`~frfdd.errors.MatrixError` naming the file.
"""

from __future__ import annotations

import csv
import zipfile
import zlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sp

from frfdd.dofs import DofIndex, format_dof
from frfdd.errors import MatrixError, ModelError, UnknownDofError
from frfdd.fe.model import ElementMatrices
from frfdd.io.matrix_checks import check_matrix_model
from frfdd.system import System, as_sparse_matrix

__all__ = ["MatrixModel", "load_matrices", "save_matrices", "read_dof_table"]


class MatrixModel:
    """A structure given by assembled matrices and, optionally, named element contributions.

    Parameters
    ----------
    K, M
        Assembled stiffness and mass (N/m…, kg…), including every element.
    dofs
        DOF labels of the rows.
    C
        Optional viscous damping, N·s/m.
    elements
        Optional ``(name, tags, dof labels, K_e, M_e)`` per element, whose contributions are part
        of ``K`` and ``M`` (needed for scenarios and group parameters).
    name
        Free text.
    rest_K, rest_M
        Optional parts of ``K`` and ``M`` outside the listed elements (e.g. supports), so that
        ``Σ contributions + rest`` is ``K`` and ``M`` (``frfdd.io.matrix_checks.check_matrix_model``
        checks it; :func:`load_matrices` runs it on every file with elements).
    """

    def __init__(self, K, M, dofs: Iterable, C=None, elements: Sequence[tuple] = (), name: str = "", *,
                 rest_K=None, rest_M=None):
        self.system = System(M=M, K=K, dofs=dofs, C=C, name=name)
        self.name = name
        self._elements: list[tuple[str, frozenset, np.ndarray, np.ndarray, np.ndarray]] = []
        for name_e, tags, labels, k_e, m_e in elements:
            idx = self.system.indices(list(labels))
            if np.unique(idx).size != idx.size:
                raise MatrixError(f"element {name_e!r}: its DOF labels repeat ({list(labels)})")
            try:
                k_e, m_e = np.asarray(k_e, dtype=float), np.asarray(m_e, dtype=float)
            except (TypeError, ValueError):
                raise MatrixError(f"element {name_e!r}: K_e and M_e must be numeric matrices") from None
            if k_e.shape != (idx.size, idx.size) or m_e.shape != (idx.size, idx.size):
                raise MatrixError(f"element {name_e!r}: K_e {k_e.shape} and M_e {m_e.shape} on its {idx.size} DOFs "
                                  f"(both must be {idx.size} × {idx.size})")
            tags = frozenset([tags] if isinstance(tags, str) else tags)
            self._elements.append((str(name_e), tags, idx, k_e, m_e))
        names = [e[0] for e in self._elements]
        if len(set(names)) != len(names):
            twice = sorted({x for x in names if names.count(x) > 1})
            raise ModelError(f"element names repeat in the matrix model (element_names): {', '.join(map(repr, twice[:4]))}")
        self._keys = [""] * len(self._elements)  # (a file's array index of each element, for messages)
        self.rest_K, self.rest_M = (None if rest is None else _rest(rest, key, self.system.n_dof)
                                    for rest, key in ((rest_K, "rest_K"), (rest_M, "rest_M")))

    @property
    def dofs(self) -> DofIndex:
        return self.system.dofs

    @property
    def elements(self) -> dict[int, str]:
        """Element id → name."""
        return {i: e[0] for i, e in enumerate(self._elements)}

    def element_id(self, name: str) -> int:
        """Element id of a named element."""
        for i, e in enumerate(self._elements):
            if e[0] == name:
                return i
        raise ModelError(f"no element is named {name!r}")

    def group(self, tag: str) -> list[int]:
        """Ids of the elements carrying ``tag``."""
        ids = [i for i, e in enumerate(self._elements) if tag in e[1]]
        if not ids:
            raise ModelError(f"no element carries the tag {tag!r}")
        return ids

    def element_matrices(self, element_id: int) -> ElementMatrices:
        """One element's stiffness and mass on its system rows."""
        if not 0 <= element_id < len(self._elements):
            raise ModelError(f"element id {element_id!r} does not exist in the matrix model")
        _, _, idx, k_e, m_e = self._elements[element_id]
        order = np.argsort(idx)
        return ElementMatrices(dofs=idx[order], K=k_e[np.ix_(order, order)], M=m_e[np.ix_(order, order)])

    def assemble(self, *, stiffness_factors: Mapping[int, float] | None = None,
                 mass_factors: Mapping[int, float] | None = None, removed: Iterable[int] = (),
                 name: str | None = None) -> System:
        """The system with element contributions scaled (factor 0 or ``removed``: taken out)."""
        k_factor = dict(stiffness_factors or {})
        m_factor = dict(mass_factors or {})
        for eid in removed:
            k_factor[eid] = 0.0
            m_factor[eid] = 0.0
        K = self.system.K.tolil(copy=True)
        M = self.system.M.tolil(copy=True)
        for eid in set(k_factor) | set(m_factor):
            em = self.element_matrices(eid)
            ix = np.ix_(em.dofs, em.dofs)
            K[ix] = K[ix].toarray() + (k_factor.get(eid, 1.0) - 1.0) * em.K
            M[ix] = M[ix].toarray() + (m_factor.get(eid, 1.0) - 1.0) * em.M
        return System(M=M.tocsr(), K=K.tocsr(), dofs=self.system.dofs, C=self.system.C,
                      name=self.name if name is None else name)


def _rest(matrix, key: str, n: int) -> sp.csr_matrix:
    out = as_sparse_matrix(matrix, key)
    if out.shape != (n, n):
        raise MatrixError(f"{key} has shape {out.shape}, expected {(n, n)} (the shape of K and M)")
    return out


def read_dof_table(path: str | Path) -> list[str]:
    """DOF labels from a CSV with a ``dof`` column, or ``node`` and ``comp`` columns."""
    try:
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise MatrixError(f"DOF table {path} cannot be read: {getattr(error, 'strerror', None) or error}") from None
    if not rows:
        raise MatrixError(f"DOF table {path} is empty")
    try:
        if "dof" in rows[0]:
            return [format_dof(r["dof"]) for r in rows]
        if {"node", "comp"} <= set(rows[0]):
            return [format_dof((int(r["node"]), r["comp"])) for r in rows]
    except (TypeError, ValueError) as error:  # (UnknownDofError is a ValueError)
        raise MatrixError(f"DOF table {path}: {error}") from None
    raise MatrixError(f"DOF table {path} needs a 'dof' column or 'node' and 'comp' columns, found {list(rows[0])}")


def _labels(values, where: str = "") -> list[str]:
    arr = np.asarray(values)
    lead = f"{where}: " if where else ""
    try:
        labels = None
        if arr.dtype == object:  # MATLAB cell arrays
            labels = [format_dof(str(np.asarray(v).ravel()[0]).strip()) for v in arr.ravel()]
        elif arr.dtype.kind in "US":
            labels = [format_dof(str(v).strip()) for v in arr.ravel()]
    except (IndexError, ValueError) as error:  # (UnknownDofError is a ValueError)
        raise MatrixError(f"{lead}{error}") from None
    if labels is not None:
        seen: set[str] = set()
        twice = [x for x in labels if x in seen or seen.add(x)]
        if twice:
            raise MatrixError(f"{lead}the DOF label{'s' if len(twice) > 1 else ''} {', '.join(twice[:4])} "
                              f"appear{'' if len(twice) > 1 else 's'} more than once (one label per row)")
        return labels
    raise MatrixError(f"{lead}DOF labels must be strings like '12:uz', got an array of {arr.dtype}")


#: What each array of an ``.npz`` matrix file holds (for the messages).
_NPZ_ENTRIES = {"K": "stiffness, n × n floats", "M": "mass, n × n floats", "C": "damping, n × n floats",
                "dofs": "DOF labels, n strings like '12:uz'", "rest_K": "stiffness outside the elements, n × n floats",
                "rest_M": "mass outside the elements, n × n floats",
                "element_names": "element names, one string per element",
                "element_tags": "element tags, one ';'-separated string per element",
                "element_dofs": "DOF labels of the element, strings like '12:uz'",
                "element_K": "stiffness of the element, a square float matrix on its DOFs",
                "element_M": "mass of the element, a square float matrix on its DOFs"}


def _npz_entry(data, path: Path, key: str):
    """One array of an ``.npz`` file; a missing, pickled or damaged one is a :class:`MatrixError`."""
    what = _NPZ_ENTRIES[key.rstrip("0123456789").rstrip("_")]
    try:
        return data[key]
    except KeyError:
        held = sorted(data.files)
        listed = ", ".join(held[:12]) + (f", … ({len(held)} in all)" if len(held) > 12 else "")
        raise MatrixError(f"{path} has no array {key!r} ({what}); it holds {listed or 'no arrays'}") from None
    except ValueError as error:
        if "allow_pickle" in str(error) or "pickled" in str(error):
            raise MatrixError(f"{path}: array {key!r} is stored as Python objects (a pickle), which frfdd does not "
                              f"load; it must be a plain array of {what} (e.g. numpy.array(labels, dtype=str) "
                              f"for labels)") from None
        raise MatrixError(f"{path}: array {key!r} ({what}) cannot be read: {error}") from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise MatrixError(f"{path}: array {key!r} ({what}) is damaged: {error}") from None


def _read_npz(path: Path) -> tuple[dict, list[tuple], list[str]]:
    """Arrays ``K``, ``M``, ``C``, ``dofs``, ``rest_K``, ``rest_M`` (``None`` when absent), the element
    records and their keys (``k`` of ``element_K_k``) of an ``.npz`` matrix file."""
    try:
        data = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        reason = "it is neither a zip archive of arrays nor a .npy file" if "pickle" in str(error) else str(error)
        raise MatrixError(f"{path} is not a readable .npz file ({reason}); write it with numpy.savez or "
                          f"frfdd.io.save_matrices") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise MatrixError(f"{path} holds one array of shape {np.shape(data)}, not an .npz archive of K, M and dofs "
                          f"(write it with numpy.savez(path, K=..., M=..., dofs=...))")
    with data:
        arrays = {key: (_npz_entry(data, path, key) if key in data.files or key in ("K", "M") else None)
                  for key in ("K", "M", "C", "dofs", "rest_K", "rest_M")}
        for key in ("K", "M", "C", "rest_K", "rest_M"):
            if arrays[key] is not None and arrays[key].dtype.kind not in "iufc":
                raise MatrixError(f"{path}: array {key!r} holds {arrays[key].dtype} values, not numbers "
                                  f"({_NPZ_ENTRIES[key]})")
        elements, keys = [], []
        orphans = sorted(k for k in data.files if k.startswith(("element_dofs_", "element_K_", "element_M_",
                                                                 "element_tags")))
        if orphans and "element_names" not in data.files:  # element arrays that would be read and not used
            raise MatrixError(f"{path}: element arrays ({', '.join(orphans[:4])}{', …' if len(orphans) > 4 else ''}) "
                              f"without 'element_names' (element names, one string per element): store the names, "
                              f"or leave the element arrays out")
        if "element_names" in data.files:
            names = np.atleast_1d(_npz_entry(data, path, "element_names"))
            tags = np.atleast_1d(_npz_entry(data, path, "element_tags")) if "element_tags" in data.files \
                else np.array([""] * names.size)
            if tags.size != names.size:
                raise MatrixError(f"{path}: 'element_tags' holds {tags.size} entries for {names.size} element names "
                                  f"(one ';'-separated string per element)")
            numbers = {k: k.rsplit("_", 1)[1] for k in orphans if k != "element_tags"}
            unused = [k for k, n in numbers.items() if not n.isdigit() or int(n) >= names.size]
            if unused:
                raise MatrixError(f"{path}: arrays {', '.join(unused[:4])} belong to no element: 'element_names' "
                                  f"holds {names.size} names (elements 0 … {names.size - 1})")
            for k, name_e in enumerate(names.ravel()):
                labels = _labels(_npz_entry(data, path, f"element_dofs_{k}"), f"{path}, array 'element_dofs_{k}'")
                elements.append((str(name_e), [t for t in str(tags.ravel()[k]).split(";") if t], labels,
                                 _npz_entry(data, path, f"element_K_{k}"), _npz_entry(data, path, f"element_M_{k}")))
                keys.append(str(k))
    return arrays, elements, keys


def _read_other(path: Path | Mapping[str, str | Path]) -> dict:
    """Arrays ``K``, ``M``, ``C`` and ``dofs`` of a ``.mat`` file or of Matrix Market files."""
    if isinstance(path, Mapping):
        missing = {"K", "M"} - set(path)
        if missing:
            raise MatrixError(f"Matrix Market input needs files for {sorted(missing)}")
        mats = {}
        for key, p in path.items():
            try:
                mats[key] = scipy.io.mmread(str(p))
            except (OSError, ValueError, TypeError, IndexError) as error:
                raise MatrixError(f"Matrix Market file {p} ({key}) cannot be read: "
                                  f"{getattr(error, 'strerror', None) or error}") from None
        return {"K": mats["K"], "M": mats["M"], "C": mats.get("C"), "dofs": None}
    try:
        data = scipy.io.loadmat(path)
    except NotImplementedError:
        raise MatrixError(f"{path} is a MATLAB v7.3 (HDF5) file, which scipy cannot read; save it with "
                          f"save(..., '-v7') in MATLAB") from None
    except (ValueError, OSError, TypeError, EOFError) as error:
        raise MatrixError(f"{path} is not a readable .mat file ({error})") from None
    for key in ("K", "M"):
        if key not in data:
            raise MatrixError(f"{path} has no variable {key!r}")
    return {"K": data["K"], "M": data["M"], "C": data.get("C"), "dofs": data.get("dofs")}


def load_matrices(path: str | Path | Mapping[str, str | Path], dofs: str | Path | Sequence[str] | None = None,
                  name: str = "") -> MatrixModel:
    """Load a structure's matrices.

    Parameters
    ----------
    path
        An ``.npz`` or ``.mat`` file, or a mapping ``{"K": "k.mtx", "M": "m.mtx", "C": …}`` of
        Matrix Market files.
    dofs
        DOF labels, or a CSV DOF table (required for Matrix Market; overrides the file's own).
    name
        Free text.

    Raises
    ------
    MatrixError
        Naming the file: one that is missing or cannot be read, a missing or pickled array (with
        what it must hold), matrices that are not square, finite and symmetric, a negative
        diagonal entry (a negative mass), and element contributions that are indefinite or do
        not add up to K and M (``frfdd.io.matrix_checks.check_matrix_model``).
    """
    elements: list[tuple] = []
    keys: list[str] = []
    if isinstance(path, Mapping):
        source = ", ".join(f"{key}: {p}" for key, p in path.items())
        arrays = _read_other(path)
    else:
        path = source = Path(path)
        if not path.exists():
            raise MatrixError(f"matrix file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix == ".npz":
            arrays, elements, keys = _read_npz(path)
        elif suffix == ".mat":
            arrays = _read_other(path)
        else:
            raise MatrixError(f"{path}: unknown matrix file type {suffix!r} (use .npz, .mat or Matrix Market .mtx)")
    if dofs is not None:
        labels = read_dof_table(dofs) if isinstance(dofs, (str, Path)) else [format_dof(d) for d in dofs]
    elif arrays.get("dofs") is not None:
        labels = _labels(arrays["dofs"], f"{source}, 'dofs'")
    else:
        raise MatrixError(f"{source}: no DOF labels: give a DOF table (dofs=...) or store 'dofs' in the file")
    try:
        for key in ("K", "M"):
            shape = np.shape(arrays[key])
            if len(shape) != 2 or shape[0] != shape[1]:
                raise MatrixError(f"{key} is not square: shape {shape}")
        if np.shape(arrays["K"]) != np.shape(arrays["M"]):
            raise MatrixError(f"K and M differ in size: {np.shape(arrays['K'])} and {np.shape(arrays['M'])}")
        if len(labels) != np.shape(arrays["K"])[0]:
            given = "the DOF table" if dofs is not None else "array 'dofs'"
            raise MatrixError(f"{given}: {len(labels)} DOF labels given for matrices of size "
                              f"{np.shape(arrays['K'])[0]} (K and M: one label per row)")
        matrices = {key: None if arrays.get(key) is None else as_sparse_matrix(arrays[key], key)
                    for key in ("K", "M", "C", "rest_K", "rest_M")}
        model = MatrixModel(matrices["K"], matrices["M"], labels, matrices["C"], elements, name=name,
                            rest_K=matrices["rest_K"], rest_M=matrices["rest_M"])
    except (MatrixError, ModelError, UnknownDofError) as error:
        raise type(error)(f"{source}: {error}") from None
    model._keys = keys
    check_matrix_model(model, str(source))
    return model


def save_matrices(model: MatrixModel | System, path: str | Path) -> Path:
    """Write a system (and a matrix model's elements and rest part) to ``.npz`` or ``.mat``; a folder gets
    Matrix Market (elements and rest part in ``.npz`` only)."""
    system = model.system if isinstance(model, MatrixModel) else model
    path = Path(path)
    labels = np.array(system.labels)
    if path.suffix.lower() == ".npz":
        arrays = {"K": system.K.toarray(), "M": system.M.toarray(), "dofs": labels}
        if system.C is not None:
            arrays["C"] = system.C.toarray()
        if isinstance(model, MatrixModel) and model._elements:
            arrays["element_names"] = np.array([e[0] for e in model._elements])
            arrays["element_tags"] = np.array([";".join(sorted(e[1])) for e in model._elements])
            for k, (_, _, idx, k_e, m_e) in enumerate(model._elements):
                arrays[f"element_dofs_{k}"] = labels[idx]
                arrays[f"element_K_{k}"] = k_e
                arrays[f"element_M_{k}"] = m_e
        for key in ("rest_K", "rest_M"):
            if getattr(model, key, None) is not None:
                arrays[key] = getattr(model, key).toarray()
        np.savez(path, **arrays)
    elif path.suffix.lower() == ".mat":
        content = {"K": system.K.tocsc(), "M": system.M.tocsc(), "dofs": np.array(labels, dtype=object)}
        if system.C is not None:
            content["C"] = system.C.tocsc()
        scipy.io.savemat(path, content)
    else:
        path.mkdir(parents=True, exist_ok=True)
        scipy.io.mmwrite(str(path / "K.mtx"), sp.coo_matrix(system.K), precision=17)
        scipy.io.mmwrite(str(path / "M.mtx"), sp.coo_matrix(system.M), precision=17)
        if system.C is not None:
            scipy.io.mmwrite(str(path / "C.mtx"), sp.coo_matrix(system.C), precision=17)
        with open(path / "dofs.csv", "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["dof"])
            writer.writerows([[label] for label in labels])
    return path


def matrix_model_from_fe(model, name: str = "") -> MatrixModel:
    """A :class:`MatrixModel` copy of an :class:`frfdd.fe.Model`, elements included (for export)."""
    system = model.assemble()
    labels = system.labels
    elements = []
    for eid, element in model.elements.items():
        em = model.element_matrices(eid)
        elements.append((element.name or f"E{eid}", element.tags, [labels[i] for i in em.dofs], em.K, em.M))
    return MatrixModel(system.K, system.M, labels, system.C, elements, name=name or system.name)


__all__ += ["matrix_model_from_fe"]
