"""Cases of the hostile campaign: catalogue specifications (matrices, python, truss) and matrices files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hostile_cases import BEAM, MODEL, PYTHON, ROOT, changed, toml


# ------------------------------------------------------------------ groups
def _spec_cases(Case, group: str, base: dict, file: str, bad: dict, typos: list, missing: list, cli_every: int):
    """A spec's key cases: every bad value of ``bad``, misspelt keys and sections, required keys left out."""
    from frfdd.catalogue import load_spec

    out = []

    def add(name, sections, names):
        text = toml(sections)

        def prepare(folder, text=text):
            (folder / file).write_text(text)

        k = len(out)
        out.append(Case(group, name, "api", lambda folder: load_spec(folder / file), names=names, prepare=prepare))
        if k % cli_every == 0:
            out.append(Case(group, name + " (CLI build)", "cli", ["catalogue", "build", file], names=names,
                            prepare=prepare))

    for (section, key), values in bad.items():
        for value in values:
            if section == "variability":  # (checked against the model when a detector is trained)
                text = toml(changed(base, section, key, value))
                out.append(Case(group, f"[{section}] {key} = {value} (CLI train-detector)", "cli",
                                ["catalogue", "train-detector", file, "-o", "d2.npz", "--per-case", "2", "--healthy",
                                 "20", "--pairs", "40"], names=key.rstrip("s"),
                                prepare=lambda folder, text=text: (folder / file).write_text(text)))
                continue
            add(f"[{section}] {key} = {value}", changed(base, section, key, value), key)
    for section, key in typos:
        wrong = key[:-2] + key[-1] + key[-2] if len(key) > 2 and key[-1] != key[-2] else key[:-1] + "_" + key[-1]
        add(f"[{section}] {key} misspelt {wrong}", changed(base, section, key, None, rename=wrong), wrong)
    for section, key in missing:
        add(f"[{section}] {key} missing", changed(base, section, key, None), key)
    for section in list(base)[1:]:
        sections = {(s + "s" if s == section else s): v for s, v in base.items()}
        add(f"[{section}] misspelt [{section}s]", sections, section + "s")
    out.append(Case(group, "control", "api", lambda folder: load_spec(folder / file), expect="ok",
                    prepare=lambda folder: (folder / file).write_text(toml(base))))
    return out


def spec_matrices_cases(Case) -> list:
    dofs = ['["99:uy"]', '["6:uq"]', '"6:uy"', "[]", '["6:uy", "6:uy"]', "[6]"]
    bad = {("catalogue", "structure"): ['"matrix"', "3"], ("catalogue", "name"): ["5", '""'],
           ("catalogue", "output"): ["5", '""'], ("catalogue", "model"): ['"nope.npz"', "5", '"."', '"beam.toml"'],
           ("catalogue", "inputs"): dofs, ("catalogue", "outputs"): dofs,
           ("catalogue", "quantity"): ['"speed"', "1"], ("catalogue", "method"): ['"fast"', "true"],
           ("catalogue", "backend"): ['"ray"'], ("catalogue", "scheduler"): ['"tcp://127.0.0.1:1"'],
           ("catalogue", "n_jobs"): ["0", "-5", '"many"', "2.5"], ("catalogue", "batch_size"): ["0", "-1", '"8"', "1.5"],
           ("damping", "zeta"): ["-0.1", "1.5", '"x"', "[]", "[0.01, -1]", "nan"], ("damping", "default"): ["2", '"x"'],
           ("lines", "n"): ["0", "-3", '"12"', "12.5", "true"], ("lines", "fmin"): ["0", "-5", '"x"', "nan", "inf", "300"],
           ("lines", "fmax"): ["0", '"x"', "inf"],
           ("scenarios", "targets"): ['["E99"]', "[]", '"E2"', "[1]", '["nosuchtag"]'],
           ("scenarios", "each"): ['["nosuchtag"]', "5"], ("scenarios", "pairs"): ['[["E1"]]', '[["E1", "E99"]]', '"E1"'],
           ("scenarios", "combinations"): ['[["E1"]]', '[["E1", "E1"]]'],
           ("scenarios", "stiffness"): ["-0.5", '"x"', "[]", "nan", "[0.5, -1]"], ("scenarios", "mass"): ["-1", '"x"'],
           ("scenarios", "undamaged"): ['"yes"', "1"],
           ("variability", "boundary"): ['"nosuch"'], ("variability", "boundary_range"): ["[2.0, 1.0]"],
           ("variability", "modulus_std"): ["-1"], ("variability", "damping_std"): ["2"],
           ("variability", "noise"): ["-0.1"], ("variability", "n_avg"): ["0"],
           ("variability", "remeasure"): ['["bogus"]'], ("variability", "false_alarm"): ["0", "1.5"],
           ("variability", "groups"): ['[{target = "E99", std = 0.1}]', '[{target = "E1", std = -1}]']}
    typos = [("catalogue", k) for k in ("structure", "model", "inputs", "outputs")] + \
            [("scenarios", "targets"), ("scenarios", "stiffness"), ("lines", "fmin"), ("lines", "n"), ("damping", "zeta")]
    missing = [("catalogue", "structure"), ("catalogue", "model"), ("catalogue", "inputs"), ("catalogue", "outputs"),
               ("lines", "fmin"), ("lines", "fmax"), ("scenarios", "targets")]
    out = _spec_cases(Case, "spec-matrices", BEAM, "spec.toml", bad, typos, missing, cli_every=6)
    from frfdd.catalogue import load_spec

    for name, data in (("empty file", b""), ("binary garbage", bytes(range(256)) * 4),
                       ("TOML syntax error", b"[catalogue\nstructure = "), ("duplicate key", b'[lines]\nn = 1\nn = 2\n'),
                       ("not UTF-8", b'[catalogue]\nname = "\xff\xfe"\n')):
        def prepare(folder, data=data):
            (folder / "spec.toml").write_bytes(data)

        out.append(Case("spec-matrices", name, "api", lambda folder: load_spec(folder / "spec.toml"), names="spec.toml",
                        prepare=prepare))
        out.append(Case("spec-matrices", name + " (CLI build)", "cli", ["catalogue", "build", "spec.toml"],
                        names="spec.toml", prepare=prepare))
    out.append(Case("spec-matrices", "spec is a folder", "cli", ["catalogue", "build", "set"], names="set"))
    out.append(Case("spec-matrices", "spec missing", "cli", ["catalogue", "build", "nope.toml"], names="nope.toml"))
    return out


def spec_python_cases(Case) -> list:
    from frfdd.catalogue import load_spec

    group, out = "spec-python", []

    def add(name, model=None, python=None, script=None, names="user_model.py", expect="refuse", quick=False,
            tail=""):
        sections = changed(PYTHON, "catalogue", "model", model) if model else {s: dict(k) for s, k in PYTHON.items()}
        if python:
            sections["python"] = python

        def prepare(folder):
            (folder / "spec.toml").write_text(toml(sections) + tail)
            if script is not None:
                (folder / "user_model.py").write_text(script)

        out.append(Case(group, name, "api", lambda folder: load_spec(folder / "spec.toml"), names=names,
                        prepare=prepare, expect=expect, timeout=20.0, quick=quick))
        if len(out) % 3 == 1 or quick:
            out.append(Case(group, name + " (CLI build)", "cli", ["catalogue", "build", "spec.toml"], names=names,
                            prepare=prepare, expect=expect, timeout=20.0))

    add("control", expect="ok")
    add("control with arguments", python={"arguments": "{n = 5}"}, expect="ok")
    add("syntax error", script="def good(:\n")
    add("exception at import", script=MODEL.replace("raise_at_import = False", "raise ImportError('no module x')"))
    add("SystemExit at import", script="raise SystemExit(4)\n")
    for function in ("fake", "raising", "returns_int", "returns_none", "needs_argument", "exits", "recursion",
                     "inconsistent", "nosuchfunction"):
        add(f"function {function}()", model=f'"user_model.py:{function}"')
    add("loops forever, timeout 0.5 s", model='"user_model.py:forever"', python={"timeout": "0.5"}, quick=True)
    for value in ("-1", "0", '"x"', "true"):
        add(f"[python] timeout = {value}", python={"timeout": value}, names="timeout")
    for value in ('"x"', "{bogus = 1}", "{n = -1}", "[1, 2]"):
        add(f"[python] arguments = {value}", python={"arguments": value}, names="arguments")
    add("model without a function", model='"user_model.py"')
    add("model with an empty function", model='"user_model.py:"')
    add("model file missing", model='"nope.py:good"', names="nope.py")
    add("model file not python", model='"beam.npz:good"', names="beam.npz")
    add("misspelt section [pyhton]", names="pyhton", tail="\n[pyhton]\ntimeout = 1\n")
    return out


def spec_truss_cases(Case) -> list:
    from frfdd.catalogue import load_spec

    group, out = "spec-truss", []
    text = (ROOT / "catalogues" / "fte.toml").read_text().replace("n = 400", "n = 10")

    def add(name, new_text, names, file="fte.toml", expect="refuse"):
        def prepare(folder):
            (folder / file).write_text(new_text)

        out.append(Case(group, name, "api", lambda folder: load_spec(folder / file), names=names, prepare=prepare,
                        expect=expect))
        if len(out) % 5 == 1:
            out.append(Case(group, name + " (CLI build)", "cli", ["catalogue", "build", file], names=names,
                            prepare=prepare, expect=expect))

    add("control", text, None, expect="ok")
    for line in [x for x in text.splitlines() if x.split(" = ")[0] in ("E_L", "I_batt", "d_K", "d_B", "d_RB", "d_TP",
                                                                      "d_MP")]:
        key = line.split(" = ")[0]
        for value in ("-1.0", "0", '"big"', "nan"):
            add(f"[parameters] {key} = {value}", text.replace(line, f"{key} = {value}"), key)
    add("[parameters] E_l misspelt", text.replace("E_L = ", "E_l = "), "E_l")
    add("[catalogue] structure = \"ftee\"", text.replace('structure = "fte"', 'structure = "ftee"'), "structure")
    add("[damping] zeta with a negative ratio", text.replace("zeta = [0.012", "zeta = [-0.012"), "zeta")
    add("[damping] default = 1.5", text.replace("default = 0.01", "default = 1.5"), "default")
    add("[lines] n = 0", text.replace("n = 10", "n = 0"), "n")
    add("[lines] fmin above fmax", text.replace("fmin = 2.0", "fmin = 80.0"), "fmin")
    nbay = '[catalogue]\nstructure = "nbay"\n\n[nbay]\n{nbay}\n\n[lines]\nn = 10\n' \
        'fmin = 2.0\nfmax = 50.0\n'
    add("nbay control", nbay.format(nbay="n_bays = 2"), None, "nbay.toml", expect="ok")
    for value in ("n_bays = 0", 'n_bays = "2"', "n_bays = 2.5", "", 'n_bays = 2\ncategories = ["bogus"]',
                  "n_bays = 2\nbays = [99]", "n_bay = 2"):
        add(f"[nbay] {value or 'n_bays missing'}", nbay.format(nbay=value), (value.split("\n")[-1].split(" ")[0]
                                                                            or "n_bays"), "nbay.toml")
    return out


def _matrix_arrays(folder: Path) -> dict:
    with np.load(folder / "beam.npz") as data:
        return dict(data)


def matrices_file_cases(Case) -> list:
    from frfdd.io import load_matrices

    group, out = "matrices-file", []

    def edit(name, change, names="beam.npz", raw=None):
        def prepare(folder):
            if raw is not None:
                raw(folder)
                return
            arrays = _matrix_arrays(folder)
            change(arrays)
            np.savez(folder / "beam.npz", **arrays)

        out.append(Case(group, name, "api", lambda folder: load_matrices(folder / "beam.npz"), names=names,
                        prepare=prepare))
        if len(out) % 4 == 1:
            out.append(Case(group, name + " (CLI build)", "cli", ["catalogue", "build", "beam.toml"], names=names,
                            prepare=prepare))

    def setitem(key, index, value, scale=False):
        def change(a):
            a[key] = a[key].astype(float) if a[key].dtype.kind in "iu" else a[key].copy()
            a[key][index] = a[key][index] * value if scale else value
        return change

    out.append(Case(group, "control", "api", lambda folder: load_matrices(folder / "beam.npz"), expect="ok"))
    edit("K asymmetric", lambda a: a["K"].__setitem__((0, 1), a["K"][0, 1] + 1.0))
    edit("M asymmetric", lambda a: a["M"].__setitem__((0, 1), a["M"][0, 1] + 1e-3))
    edit("K indefinite (a negative diagonal)", setitem("K", (0, 0), -1.0, scale=True))
    edit("a negative mass", setitem("M", (3, 3), -10.0, scale=True))
    edit("NaN in K", setitem("K", (2, 2), np.nan))
    edit("inf in M", setitem("M", (1, 1), np.inf))
    edit("NaN in an element's K_e", setitem("element_K_2", (0, 0), np.nan))
    edit("K not square", lambda a: a.__setitem__("K", a["K"][:, :-1]))
    edit("M of another size than K", lambda a: a.__setitem__("M", a["M"][:-1, :-1]))
    edit("K one-dimensional", lambda a: a.__setitem__("K", np.diag(a["K"]).copy()))
    edit("K three-dimensional", lambda a: a.__setitem__("K", a["K"][None]))
    edit("K complex", lambda a: a.__setitem__("K", a["K"] * (1 + 0j)))
    edit("K as strings", lambda a: a.__setitem__("K", a["K"].astype(str)))
    edit("a DOF label too few", lambda a: a.__setitem__("dofs", a["dofs"][:-1]), "dofs")
    edit("a DOF label twice", lambda a: a.__setitem__("dofs", np.array([*a["dofs"][:-1], a["dofs"][0]])), "dofs")
    edit("a DOF label malformed", lambda a: a.__setitem__("dofs", np.array(["x:uq", *a["dofs"][1:]])), "dofs")
    edit("DOF labels as integers", lambda a: a.__setitem__("dofs", np.arange(len(a["dofs"]))), "dofs")
    edit("DOF labels pickled", lambda a: a.__setitem__("dofs", np.array(list(a["dofs"]), dtype=object)), "dofs")
    edit("an element name twice", lambda a: a.__setitem__("element_names", np.array(
        [*a["element_names"][:-1], a["element_names"][0]])), "element_names")
    for key in ("K", "M", "dofs", "element_names", "element_dofs_1", "element_K_1", "element_M_1"):
        edit(f"array {key} missing", lambda a, key=key: a.pop(key), key)
    edit("element E2 at 3 times its share", setitem("element_K_2", slice(None), 3.0, scale=True), "E2")
    edit("element E3 mass at twice its share", setitem("element_M_3", slice(None), 2.0, scale=True), "E3")
    edit("element DOFs naming an unknown DOF", lambda a: a.__setitem__("element_dofs_4", np.array(
        ["99:uy", *a["element_dofs_4"][1:]])), "99:uy")
    edit("element K_e of the wrong shape", lambda a: a.__setitem__("element_K_4", a["element_K_4"][:-1, :-1]), "E4")
    edit("element K_e asymmetric", lambda a: a["element_K_4"].__setitem__((0, 1), a["element_K_4"][0, 1] + 1.0), "E4")
    edit("element_tags too short", lambda a: a.__setitem__("element_tags", a["element_tags"][:2]), "element_tags")
    edit("rest_K of the wrong shape", lambda a: a.__setitem__("rest_K", np.eye(3)), "rest_K")
    edit("rest_K with a negative diagonal", lambda a: a.update(rest_K=-np.eye(len(a["dofs"])),
                                                               K=a["K"] - np.eye(len(a["dofs"]))), "rest_K")
    edit("a text file", None, raw=lambda f: (f / "beam.npz").write_text("not an archive"))
    edit("an empty file", None, raw=lambda f: (f / "beam.npz").write_bytes(b""))
    edit("a truncated archive", None, raw=lambda f: (f / "beam.npz").write_bytes((f / "beam.npz").read_bytes()[:900]))
    edit("a folder", None, raw=lambda f: ((f / "beam.npz").unlink(), (f / "beam.npz").mkdir()))
    edit("a missing file", None, raw=lambda f: (f / "beam.npz").unlink())
    return out
