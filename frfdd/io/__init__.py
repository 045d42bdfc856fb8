"""Data in and out: UFF dataset 58 (through pyuff), FE matrices from other codes, CSV tables."""

from frfdd.io.matrices import MatrixModel, load_matrices, save_matrices
from frfdd.io.tables import write_frf_csv, write_modes_csv
from frfdd.io.uff import UFFError, read_uff, resample, write_uff

__all__ = [
    "read_uff",
    "write_uff",
    "resample",
    "UFFError",
    "MatrixModel",
    "load_matrices",
    "save_matrices",
    "write_frf_csv",
    "write_modes_csv",
]
