"""The command list ``frfdd`` and ``frfdd info`` print."""

__all__ = ["COMMANDS"]

#: One line (or two) per command.
COMMANDS = """commands (each takes --threads N before it: BLAS threads of this process, default 1):
  frfdd study fte [--quick] [--output DIR] [--sets N] [--realisations K] [--n-jobs N] [--seed N]
        [--noise EPS]
        [--as-built NAME=VALUE ...]   the truss study: update, catalogue, detection (Tables 1-3)
  frfdd study fte-monitor [--quick] [--output DIR] [--realisations K] [--sets N] [--n-jobs N]
        [--protocol monitor|spec]   monitoring from the baseline, or each re-assembled test fitted alone
  frfdd study fte-update [same options]   the truss updating study (Tables 1-2)
  frfdd study fte-robustness [--output DIR] [--sets N] [--n-jobs N]   detectors against nuisances
  frfdd study z24 [--output DIR] [--seed N] [--seeds N] [--n-jobs J] [--set NAME=VALUE ...]   the bridge study
  frfdd catalogue build SPEC.toml [--n-jobs N] [--backend loky|dask] [--scheduler ADDR]
  frfdd catalogue info FILE | frfdd catalogue verify FILE
  frfdd detect --catalogue FILE --measured DIR [--frfs common|driving|OUT/IN,...] [--top N]
  frfdd catalogue train-detector SPEC.toml|FILE.h5 -o DETECTOR.npz [--frfs all|driving|OUT/IN,...]
        [--per-case N] [--healthy N] [--pairs N] [--n-jobs N]   physics variants ([variability]) or FRFs
  frfdd detect --detector DETECTOR.npz [--baseline DIR] --measured DIR [--measured DIR ...] | --batch FOLDER
        [--csv FILE]   the verdict of each set: unchanged / damaged (case or group, severity) / not in it
  frfdd monitor fit SPEC.toml --baseline DIR [--baseline DIR ...] [--period FOLDER] -o MONITOR.npz
        [--members NAME ...] [--losses L,...] [--retests N] [--n-jobs N]   the model fitted to a baseline
  frfdd detect --monitor MONITOR.npz --measured DIR | --batch FOLDER [--csv FILE]
        the change since the baseline: no change / damaged (member, loss ±2σ) / changed, not one member"""
