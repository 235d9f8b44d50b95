"""The robustness campaign of issue 27, run as a user would: the command line, hostile inputs, odd environments.

Each case runs ``python -m sensorimotor ...`` in a subprocess and is classified:

- **clean error**: a non-zero status and one line ``error: ...`` of ours (no traceback, not the
  internal-error line), where the case expects a refusal;
- **correct**: status 0 and the case's own check of the result holds;
- **internal error**: the generic line (``rerun with --debug``) or a traceback;
- **silent wrong**: status 0 where a refusal was due, or a result that fails the case's check;
- **data lost**: a file the user had is changed or gone, or a refused command left files behind.

::

    python benchmarks/robustness.py [--only CATEGORY] [--json results.json]

It prints one row per category (cases, clean error, correct, internal error, silent wrong, data
lost) and every case that is not clean or correct. The exit status is 1 if any case is an
internal error, silently wrong or lost data.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

PY = sys.executable
EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "sensorimotor" / "data" / "examples"


@dataclass
class Run:
    rc: int
    out: str
    err: str


@dataclass
class Case:
    category: str
    name: str
    argv: list[str]
    expect: str  # "refuse", "ok" or "either"
    check: Callable[[Run], bool] = lambda r: True
    keep: list[Path] = field(default_factory=list)  # the user's files: must not change
    absent: list[Path] = field(default_factory=list)  # must not exist after a refusal
    env: dict[str, str] = field(default_factory=dict)
    shell: str | None = None  # run through bash instead (redirections, a deleted cwd)
    cwd: Path | None = None
    message: str = ""  # a refusal must say this (the file it refuses, say)


def sm(*args: str | Path) -> list[str]:
    return [PY, "-m", "sensorimotor", *map(str, args)]


def run(
    argv: list[str], *, env: dict[str, str] | None = None, shell: str | None = None, cwd: Path | None = None
) -> Run:
    full_env = {**os.environ, **(env or {})}
    cmd = ["bash", "-c", shell] if shell is not None else argv
    p = subprocess.run(cmd, capture_output=True, text=True, env=full_env, cwd=cwd, timeout=900, check=False)
    return Run(p.returncode, p.stdout, p.stderr)


def snapshot(paths: list[Path]) -> dict[str, str]:
    out: dict[str, str] = {}
    for root in paths:
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file()) if root.exists() else []
        for f in files:
            out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def classify(case: Case, r: Run, before: dict[str, str]) -> str:
    lines = [ln for ln in r.err.splitlines() if ln.strip()]
    internal = "rerun with --debug" in r.err or "Traceback" in r.err
    errors = [ln for ln in lines if ln.startswith("error: ")]
    if snapshot(case.keep) != before or (r.rc != 0 and any(p.exists() for p in case.absent)):
        return "data lost"
    if internal:
        return "internal error"
    if r.rc != 0:
        clean = len(errors) == 1 and case.expect in ("refuse", "either") and case.message in errors[0]
        return "clean error" if clean else "silent wrong"
    if case.expect == "refuse":
        return "silent wrong"
    return "correct" if case.check(r) else "silent wrong"


# -- shared inputs ---------------------------------------------------------------------------
class Inputs(Mapping[str, Path]):
    """The example dataset, a recogniser and an active model fitted on it, each made when first asked for.

    So ``--only CATEGORY`` fits only the models its cases use.
    """

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.made: dict[str, Path] = {}

    def _make(self, key: str) -> Path:
        out = self.tmp / key
        if key == "ds":
            argv = sm("data", "example", "--format", "csv-wav", out, "--quiet")
        elif key == "recognizer":
            argv = sm("model", "fit", "--data", self["ds"], "--out", out)
        elif key == "active":
            argv = sm("model", "fit-active", "--data", self["ds"], "--out", out, "--quiet")
        else:
            raise KeyError(key)
        subprocess.run(argv, check=True, capture_output=True)
        return out

    def __getitem__(self, key: str) -> Path:
        if key not in self.made:
            self.made[key] = self._make(key)
        return self.made[key]

    def __iter__(self) -> Iterator[str]:
        return iter(("ds", "recognizer", "active"))

    def __len__(self) -> int:
        return 3


def copy_model(src: Path, dest: Path, edit: Callable[[dict], None] | None = None, arrays: bytes | None = None) -> Path:
    shutil.copytree(src, dest)
    if edit is not None:
        meta = json.loads((dest / "model.json").read_text())
        edit(meta)
        (dest / "model.json").write_text(json.dumps(meta))
    if arrays is not None:
        (dest / "arrays.npz").write_bytes(arrays)
    return dest


def nan_arrays(src: Path, match: str) -> bytes:
    buf = io.BytesIO()
    with np.load(src / "arrays.npz") as z:
        arrays = {k: (np.full_like(z[k], np.nan) if match in k and z[k].dtype.kind == "f" else z[k]) for k in z.files}
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def huge_header_npz() -> bytes:
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**13,)}
    npy = io.BytesIO()
    np.lib.format.write_array_header_1_0(npy, header)
    npy.write(b"\0" * 64)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("train_codes.npy", npy.getvalue())
    return buf.getvalue()


def renamed_source(dest: Path, names: dict[str, str]) -> Path:
    """The bundled csv-wav example with objects renamed (``names``: old -> new), written as CSV."""
    shutil.copytree(EXAMPLES / "csv-wav", dest)
    for table in ("objects.csv", "manifest.csv"):
        path = dest / table
        rows = list(csv.reader(path.open(newline="", encoding="utf-8")))
        col = 0
        for row in rows[1:]:
            row[col] = names.get(row[col], row[col])
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\r\n").writerows(rows)
        path.write_text(buf.getvalue(), encoding="utf-8", newline="")
    return dest


def objects_json(ds: Path) -> list[str]:
    r = run(sm("data", "objects", ds, "--json"))
    return sorted(o["name"] for o in json.loads(r.out)) if r.rc == 0 else []


# -- the cases -------------------------------------------------------------------------------
def output_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    mine = tmp / "mine"
    mine.mkdir()
    (mine / "results.json").write_text('{"my": "own results"}\n')
    (mine / "report.html").write_text("<p>my own report</p>\n")
    users_model = tmp / "users-model"
    users_model.mkdir()
    (users_model / "model.json").write_text('{"mine": true}\n')
    ds = inp["ds"]
    return [
        Case("1 outputs", "reproduce --out a folder of the user's files", sm("reproduce", "recognition", "--data", ds,
             "--out", mine, "--quiet", "--scheduler", "serial"), "refuse", keep=[mine]),
        Case("1 outputs", "model fit-active --out the user's model.json", sm("model", "fit-active", "--data", ds,
             "--out", users_model, "--quiet"), "refuse", keep=[users_model]),
        Case("1 outputs", "reproduce --out DATASET", sm("reproduce", "recognition", "--data", ds, "--out", ds,
             "--quiet", "--scheduler", "serial"), "refuse", keep=[ds]),
        Case("1 outputs", "model fit --out DATASET", sm("model", "fit", "--data", ds, "--out", ds), "refuse",
             keep=[ds]),
        Case("1 outputs", "demo --out a folder of the user's files", sm("demo", "--out", mine, "--cache",
             tmp / "demo-cache", "--quiet"), "refuse", keep=[mine], absent=[tmp / "demo-cache"]),
    ]  # fmt: skip


def model_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    act, rec, ds = inp["active"], inp["recognizer"], inp["ds"]
    explore = lambda m: sm("explore", "--model", m, "--scene", "sinapov2011", "--out", tmp / "explored")  # noqa: E731
    recognize = lambda m: sm("model", "recognize", m, "--data", ds, "--object", "red_cup", "--trial", "1")  # noqa: E731
    cases = []
    damaged: list[tuple[str, str, Path]] = [
        ("3 damaged models", "active model: NaN coefficients",
         copy_model(act, tmp / "m-nan", arrays=nan_arrays(act, "coef"))),
        ("3 damaged models", "recogniser: k = 0", copy_model(rec, tmp / "m-k0", lambda m: m.update(k=0))),
        ("7 hostile models", "arrays.npz: .npy header claiming 10^13 values",
         copy_model(act, tmp / "m-huge", arrays=huge_header_npz())),
        ("7 hostile models", "model.json: costs {lift: cheap}", copy_model(act, tmp / "m-cheap",
         lambda m: m.update(costs={b: "cheap" for b in m["costs"]}))),
        ("7 hostile models", "model.json: generation as a list", copy_model(act, tmp / "m-gen",
         lambda m: m["training"].update(generation=[1, 2]))),
        ("7 hostile models", "model.json: settle_time 1e4", copy_model(act, tmp / "m-settle",
         lambda m: m["training"].update(generation={"preset": "sinapov2011", "seed": 0, "n_objects": 3,
                                                    "config_overrides": {"settle_time": 1e4}}))),
    ]  # fmt: skip
    deep = copy_model(act, tmp / "m-deep")
    (deep / "model.json").write_text("[" * 200_000 + "]" * 200_000)
    damaged.append(("7 hostile models", "model.json: 200,000-deep JSON", deep))
    digits = copy_model(act, tmp / "m-digits")
    (digits / "model.json").write_text('{"kind": "sensorimotor.active-model", "schema_version": ' + "9" * 5000 + "}")
    damaged.append(("7 hostile models", "model.json: a 5,000-digit integer", digits))
    for category, name, model in damaged:
        argv = recognize(model) if "recogniser" in name else explore(model)
        cases.append(Case(category, name, argv, "refuse", keep=[model], message=str(model)))
    # The control: the undamaged recogniser answers (so each refusal above is the damage's).
    cases.append(Case("3 damaged models", "the undamaged recogniser (control)", recognize(rec), "ok",
                      lambda r: "recognised: " in r.out))  # fmt: skip
    return cases


def name_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    cases = []
    hostile = {
        "red_cup": "red\ncup", "blue_cup": "blue\rcup", "small_ball": "ball\u2028small", "large_ball": 'big,"ball"'
    }  # fmt: skip
    src = renamed_source(tmp / "names-src", hostile)
    once, exported, twice = tmp / "names-once", tmp / "names-export", tmp / "names-twice"
    want = sorted(hostile.values())
    cases.append(Case("4 names", "import csv-wav with a quoted LF, a CR, U+2028, quotes and a comma",
                      sm("data", "import", "csv-wav", src, once, "--quiet"), "ok",
                      lambda r: objects_json(once) == want, keep=[src]))  # fmt: skip
    cases.append(Case("4 names", "export csv-wav of those names", sm("data", "export", once, exported, "--format",
                      "csv-wav", "--quiet"), "ok", lambda r: (exported / "manifest.csv").is_file()))  # fmt: skip
    cases.append(Case("4 names", "import the export again: the same names", sm("data", "import", "csv-wav", exported,
                      twice, "--quiet"), "ok", lambda r: objects_json(twice) == want))  # fmt: skip
    math = renamed_source(tmp / "math-src", {"red_cup": "mug_$5_or_$10"})
    math_ds = tmp / "math-ds"
    cases.append(Case("5 math text", "import an object named mug_$5_or_$10", sm("data", "import", "csv-wav", math,
                      math_ds, "--quiet"), "ok", lambda r: "mug_$5_or_$10" in objects_json(math_ds)))  # fmt: skip
    png = tmp / "mug.png"
    cases.append(Case("5 math text", "plot one of its interactions", sm("plot", "interaction", math_ds,
                      "mug_$5_or_$10/press/1", "--out", png), "ok",
                      lambda r: png.read_bytes()[:4] == b"\x89PNG"))  # fmt: skip
    esc = renamed_source(tmp / "esc-src", {"red_cup": "\x1b]0;pwned\x07\x1b[2J"})
    esc_ds = tmp / "esc-ds"
    cases.append(Case("6 terminal escapes", "import a name with ESC]0;..BEL ESC[2J", sm("data", "import", "csv-wav",
                      esc, esc_ds, "--quiet"), "ok"))  # fmt: skip
    for extra in ([], ["--csv"]):
        cases.append(Case("6 terminal escapes", f"data objects {' '.join(extra)}".strip(), sm("data", "objects",
                          esc_ds, *extra), "ok", lambda r: "\x1b" not in r.out and "\x07" not in r.out))  # fmt: skip
    return cases


def environment_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    ds = inp["ds"]
    gone = tmp / "gone"
    latin = os.fsdecode(str(tmp).encode() + b"/latin\xe9")
    newline = tmp / "two\nlines"
    run_out = tmp / "ascii-run"
    imported = tmp / "closed-stdout"
    cases = [
        Case("10 paths and environments", "--out with a byte that is not UTF-8", sm("reproduce", "recognition",
             "--data", ds, "--out", latin, "--quiet", "--scheduler", "serial"), "refuse", absent=[Path(latin)]),
        Case("10 paths and environments", "a newline in a path", sm("data", "info", newline), "refuse",
             lambda r: True),
        Case("10 paths and environments", "PYTHONIOENCODING=ascii, a finished run's headline",
             sm("reproduce", "recognition", "--data", ds, "--out", run_out, "--scheduler", "serial"), "ok",
             lambda r: "%" in r.out, env={"PYTHONIOENCODING": "ascii"}),
        Case("10 paths and environments", "stdout closed (>&-) during an import", [], "ok",
             lambda r: (imported / "schema.json").is_file(),
             shell=f"{PY} -m sensorimotor data import csv-wav '{EXAMPLES / 'csv-wav'}' '{imported}' >&-"),
        Case("10 paths and environments", "a deleted working directory, absolute paths, 2 workers", [], "ok",
             lambda r: (tmp / "cwd-run" / "results.json").is_file(),
             shell=f"mkdir -p '{gone}' && cd '{gone}' && rmdir '{gone}' && {PY} -m sensorimotor reproduce recognition "
             f"--data '{ds}' --out '{tmp / 'cwd-run'}' --quiet --workers 2"),
        Case("10 paths and environments", "a deleted working directory, a relative --out", [], "refuse",
             shell=f"mkdir -p '{gone}2' && cd '{gone}2' && rmdir '{gone}2' && {PY} -m sensorimotor reproduce "
             f"recognition --data '{ds}' --out runs/x --quiet"),
        Case("9 full and read-only disks", "stdout to /dev/full", [], "refuse",
             shell=f"{PY} -m sensorimotor data info '{ds}' > /dev/full"),
    ]  # fmt: skip
    full, ro = tmp / "full", tmp / "ro"
    full.mkdir()
    ro.mkdir()
    mounted = all(
        subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(d)], capture_output=True).returncode == 0
        for opts, d in (("size=64k", full), ("ro,size=64k", ro))
    )
    if mounted:
        (full / "fill").write_bytes(b"\0" * 60 * 1024)
        for label, where in (("full", full), ("read-only", ro)):
            for argv in (["model", "fit"], ["model", "fit-active", "--quiet"],
                         ["reproduce", "recognition", "--quiet", "--scheduler", "serial"]):  # fmt: skip
                out = where / "out"
                cases.append(Case("9 full and read-only disks", f"{' '.join(argv[:2])} --out on a {label} disk",
                                  sm(*argv, "--data", ds, "--out", out), "refuse", absent=[out]))  # fmt: skip
    return cases


def other_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    ds = inp["ds"]
    one = renamed_source(tmp / "one-src", {})
    rows = list(csv.reader((one / "manifest.csv").open(newline="", encoding="utf-8")))
    keep_rows = [rows[0]] + [r for r in rows[1:] if r[1] != "shake" or r[0] == "red_cup"]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(keep_rows)
    (one / "manifest.csv").write_text(buf.getvalue(), encoding="utf-8")
    one_ds = tmp / "one-ds"
    subprocess.run(sm("data", "import", "csv-wav", one, one_ds, "--quiet"), check=True, capture_output=True)
    twin = tmp / "twin"
    subprocess.run(sm("data", "example", "--format", "csv-wav", twin, "--quiet"), check=True, capture_output=True)
    resumed = tmp / "resumed"
    subprocess.run(sm("reproduce", "recognition", "--data", ds, "--out", resumed, "--quiet", "--scheduler", "serial"),
                   check=True, capture_output=True)  # fmt: skip
    hidden = tmp / "hidden-src"
    shutil.copytree(EXAMPLES / "features-csv", hidden)
    (hidden / "..evil_audio.csv").write_text("object,trial,f0\nx,1,0\n")
    return [
        Case("8 one-object context", "model fit-active on a context recorded for one object",
             sm("model", "fit-active", "--data", one_ds, "--out", tmp / "one-model", "--quiet"), "refuse",
             absent=[tmp / "one-model"]),
        Case("13 fingerprints", "reproduce resumes against an identical, separately written dataset",
             sm("reproduce", "recognition", "--data", twin, "--out", resumed, "--scheduler", "serial"), "ok",
             lambda r: "resumed from checkpoints" in r.out),
        Case("14 skipped entries", "features-csv import with a hidden ..evil_audio.csv",
             sm("data", "import", "features-csv", hidden, tmp / "hidden-ds"), "ok",
             lambda r: "..evil_audio.csv" in r.err, keep=[hidden]),
    ]  # fmt: skip


def concurrent_case(tmp: Path) -> tuple[str, str, str]:
    """``data validate`` ten times while ``simulate`` appends (not a Case: two processes at once)."""
    out = tmp / "growing"
    sim = subprocess.Popen(sm("simulate", "demo", "--objects", "4", "--trials", "3", "--out", out, "--quiet"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
    results = []
    try:
        deadline = time.monotonic() + 120
        while not (out / "schema.json").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        for _ in range(10):
            r = run(sm("data", "validate", out))
            results.append(r)
    finally:
        sim.wait(timeout=900)
    bad = [r for r in results if r.rc != 0 or "INVALID" in r.out]
    internal = [r for r in results if "rerun with --debug" in r.err or "Traceback" in r.err]
    if internal:
        return "internal error", "data validate during simulate", internal[0].err[-300:]
    if bad:
        return "silent wrong", "data validate during simulate (a healthy dataset called invalid)", bad[0].out[-300:]
    return "correct", "data validate x10 during simulate: valid each time", ""


def dask_cases(tmp: Path, inp: Mapping[str, Path]) -> list[Case]:
    return [
        Case("11 dask", "a scheduler with no worker, --dask-wait-for-workers 5", [], "refuse",
             shell=f"{PY} -m distributed.cli.dask_scheduler --port 0 --no-dashboard > '{tmp}/sched.log' 2>&1 & S=$!; "
             f"for i in $(seq 100); do A=$(grep -o 'tcp://[0-9.:]*' '{tmp}/sched.log' | head -1); "
             f"[ -n \"$A\" ] && break; sleep 0.1; done; {PY} -m sensorimotor reproduce recognition "
             f"--data '{inp['ds']}' --out '{tmp}/dask-run' --quiet --scheduler $A --dask-wait-for-workers 5; "
             "rc=$?; kill $S; exit $rc"),
    ]  # fmt: skip


#: Each maker of cases, with the categories of its cases (``--only`` skips the makers it leaves out).
MAKERS: list[tuple[Callable[[Path, Mapping[str, Path]], list[Case]], tuple[str, ...]]] = [
    (output_cases, ("1 outputs",)),
    (model_cases, ("3 damaged models", "7 hostile models")),
    (name_cases, ("4 names", "5 math text", "6 terminal escapes")),
    (environment_cases, ("9 full and read-only disks", "10 paths and environments")),
    (other_cases, ("8 one-object context", "13 fingerprints", "14 skipped entries")),
    (dask_cases, ("11 dask",)),
]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", help="run the categories whose name contains this")
    parser.add_argument("--json", type=Path, help="also write every case's outcome as JSON")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    with tempfile.TemporaryDirectory(prefix="robustness-") as t:
        tmp = Path(t)
        inp = Inputs(tmp)
        cases: list[Case] = []
        for make, categories in MAKERS:
            if not args.only or any(args.only in c for c in categories):
                cases += make(tmp, inp)
        outcomes: list[tuple[str, str, str, str]] = []
        try:
            for case in cases:
                if args.only and args.only not in case.category:
                    continue
                before = snapshot(case.keep)
                r = run(case.argv, env=case.env, shell=case.shell, cwd=case.cwd)
                outcomes.append((case.category, case.name, classify(case, r, before), r.err.strip()[-240:]))
            if not args.only or args.only in "2 readers vs simulate":
                got, name, detail = concurrent_case(tmp)
                outcomes.append(("2 readers vs simulate", name, got, detail))
        finally:
            for m in (tmp / "full", tmp / "ro"):
                subprocess.run(["umount", str(m)], capture_output=True, check=False)
    kinds = ["clean error", "correct", "internal error", "silent wrong", "data lost"]
    cats = sorted({c for c, *_ in outcomes}, key=lambda c: int(c.split()[0]))
    print("| category | cases | " + " | ".join(kinds) + " |")
    print("|---|" + "---|" * (len(kinds) + 1))
    for c in [*cats, "all"]:
        rows = [o for o in outcomes if c in ("all", o[0])]
        counts = [sum(o[2] == k for o in rows) for k in kinds]
        print(f"| {c} | {len(rows)} | " + " | ".join(map(str, counts)) + " |")
    failures = [o for o in outcomes if o[2] not in ("clean error", "correct")]
    for c, name, got, detail in failures:
        print(f"\n{got}: [{c}] {name}\n  {detail}")
    if args.json:
        keys = ("category", "case", "outcome", "stderr")
        records = [dict(zip(keys, o, strict=True)) for o in outcomes]
        args.json.write_text(json.dumps(records, indent=2, ensure_ascii=False))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
