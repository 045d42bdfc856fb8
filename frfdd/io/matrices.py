"""Mass, stiffness and damping matrices from other FE codes: Matrix Market, MATLAB ``.mat``, ``.npz``.

A :class:`MatrixModel` is a system given by its matrices (and, optionally, its element
contributions with names and tags).  It offers the model interface the rest of frfdd uses —
``assemble(stiffness_factors=, mass_factors=, removed=)``, ``group(tag)``, ``element_id(name)``,
``element_matrices(id)`` — so imported matrices work with updating (group scaling) and with
catalogues of element-group scenarios just like a :class:`frfdd.fe.Model`.

File layouts:

* ``.npz``: arrays ``K``, ``M`` (dense), optional ``C``, ``dofs`` (labels ``"node:comp"``);
  optional elements ``element_names``, ``element_tags`` (``;``-separated), and per element ``k``
  ``element_dofs_k`` (labels), ``element_K_k``, ``element_M_k``;
* ``.mat``: variables ``K``, ``M`` (dense or sparse), optional ``C``, and ``dofs`` (a cell or
  char array of labels), or the DOF table given separately;
* Matrix Market: one ``.mtx`` file per matrix, with a DOF table (CSV with a ``dof`` column of
  labels, or ``node`` and ``comp`` columns).
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sp

from frfdd.dofs import DofIndex, format_dof
from frfdd.errors import MatrixError, ModelError
from frfdd.fe.model import ElementMatrices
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
    """

    def __init__(self, K, M, dofs: Iterable, C=None, elements: Sequence[tuple] = (), name: str = ""):
        self.system = System(M=M, K=K, dofs=dofs, C=C, name=name)
        self.name = name
        self._elements: list[tuple[str, frozenset, np.ndarray, np.ndarray, np.ndarray]] = []
        for name_e, tags, labels, k_e, m_e in elements:
            idx = self.system.indices(list(labels))
            k_e, m_e = np.asarray(k_e, dtype=float), np.asarray(m_e, dtype=float)
            if k_e.shape != (idx.size, idx.size) or m_e.shape != (idx.size, idx.size):
                raise MatrixError(f"element {name_e!r}: matrices {k_e.shape}/{m_e.shape} for {idx.size} DOFs")
            tags = frozenset([tags] if isinstance(tags, str) else tags)
            self._elements.append((str(name_e), tags, idx, k_e, m_e))
        names = [e[0] for e in self._elements]
        if len(set(names)) != len(names):
            raise ModelError("element names repeat in the matrix model")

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


def read_dof_table(path: str | Path) -> list[str]:
    """DOF labels from a CSV with a ``dof`` column, or ``node`` and ``comp`` columns."""
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise MatrixError(f"DOF table {path} is empty")
    if "dof" in rows[0]:
        return [format_dof(r["dof"]) for r in rows]
    if {"node", "comp"} <= set(rows[0]):
        return [format_dof((int(r["node"]), r["comp"])) for r in rows]
    raise MatrixError(f"DOF table {path} needs a 'dof' column or 'node' and 'comp' columns, found {list(rows[0])}")


def _labels(values) -> list[str]:
    arr = np.asarray(values)
    if arr.dtype == object:  # MATLAB cell arrays
        return [format_dof(str(np.asarray(v).ravel()[0]).strip()) for v in arr.ravel()]
    if arr.dtype.kind in "US":
        return [format_dof(str(v).strip()) for v in arr.ravel()]
    raise MatrixError(f"DOF labels must be strings like '12:uz', got an array of {arr.dtype}")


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
    """
    C = None
    elements: list[tuple] = []
    if isinstance(path, Mapping):
        missing = {"K", "M"} - set(path)
        if missing:
            raise MatrixError(f"Matrix Market input needs files for {sorted(missing)}")
        mats = {key: scipy.io.mmread(str(p)) for key, p in path.items()}
        K, M, C = mats["K"], mats["M"], mats.get("C")
        labels = None
    else:
        path = Path(path)
        if not path.exists():
            raise MatrixError(f"matrix file {path} does not exist")
        suffix = path.suffix.lower()
        if suffix == ".npz":
            data = np.load(path, allow_pickle=False)
            for key in ("K", "M"):
                if key not in data:
                    raise MatrixError(f"{path} has no array {key!r} (found {sorted(data.files)})")
            K, M = data["K"], data["M"]
            C = data["C"] if "C" in data else None
            labels = _labels(data["dofs"]) if "dofs" in data else None
            if "element_names" in data:
                tags = data["element_tags"] if "element_tags" in data else [""] * len(data["element_names"])
                for k, name_e in enumerate(data["element_names"]):
                    elements.append((str(name_e), [t for t in str(tags[k]).split(";") if t],
                                     _labels(data[f"element_dofs_{k}"]), data[f"element_K_{k}"],
                                     data[f"element_M_{k}"]))
        elif suffix == ".mat":
            data = scipy.io.loadmat(path)
            for key in ("K", "M"):
                if key not in data:
                    raise MatrixError(f"{path} has no variable {key!r}")
            K, M = data["K"], data["M"]
            C = data.get("C")
            labels = _labels(data["dofs"]) if "dofs" in data else None
        else:
            raise MatrixError(f"{path}: unknown matrix file type {suffix!r} (use .npz, .mat or Matrix Market .mtx)")
    if dofs is not None:
        labels = read_dof_table(dofs) if isinstance(dofs, (str, Path)) else [format_dof(d) for d in dofs]
    if labels is None:
        raise MatrixError("no DOF labels: give a DOF table (dofs=...) or store 'dofs' in the file")
    for key, matrix in (("K", K), ("M", M)):
        shape = matrix.shape
        if len(shape) != 2 or shape[0] != shape[1]:
            raise MatrixError(f"{key} is not square: shape {shape}")
    return MatrixModel(as_sparse_matrix(K, "K"), as_sparse_matrix(M, "M"), labels,
                       None if C is None else as_sparse_matrix(C, "C"), elements, name=name)


def save_matrices(model: MatrixModel | System, path: str | Path) -> Path:
    """Write a system (and a matrix model's elements) to ``.npz`` or ``.mat``; a folder gets Matrix Market."""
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
