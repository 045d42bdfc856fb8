"""Data in and out: UFF dataset 58 FRFs and time histories (through pyuff), FE matrices from other codes, CSV tables."""

from frfdd.io.matrices import MatrixModel, load_matrices, matrix_model_from_fe, save_matrices
from frfdd.io.tables import markdown_table, write_frf_csv, write_modes_csv, write_table
from frfdd.io.uff import UFFError, read_uff, resample, write_uff
from frfdd.io.uff_time import TimeHistories, read_uff_time, write_uff_time

__all__ = [
    "matrix_model_from_fe",
    "read_uff",
    "write_uff",
    "resample",
    "read_uff_time",
    "write_uff_time",
    "TimeHistories",
    "UFFError",
    "MatrixModel",
    "load_matrices",
    "save_matrices",
    "write_frf_csv",
    "write_modes_csv",
    "write_table",
    "markdown_table",
]
