"""The bridge: the two-stage damage-function identification with its uncertainty (simulated data)."""
from pathlib import Path

from frfdd.studies.z24 import run_z24_study

summary = run_z24_study("z24")                         # the study writes its tables and plots here
print(sorted(p.name for p in Path("z24").glob("*.png")))
