"""Hostile input through every subcommand (issue 12).

Two parts:

* user text is never markup: names holding ``[/]``, ``[/b]``, ``[bold]`` or ``:smile:``
  (surfaces, states, model, loop and channel names, file names, values) go through every
  subcommand and come out verbatim;
* a hypothesis fuzz: every subcommand with random and hostile arguments and files
  (markup, huge and tiny numbers, NaN, wrong types, wrong shapes, bad encodings, missing
  files, existing outputs).  Every run must end with exit 0 and valid output (one JSON
  object with ``--json``), or exit 2 with exactly one ``error:`` line on stderr — never a
  traceback, never exit 3 (an internal error), never a hang (a per-case alarm).
"""

from __future__ import annotations

import json
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import aeroftc
from aeroftc import AeroftcError
from aeroftc import report as report_mod
from aeroftc.cli import app

runner = CliRunner()
SUBCOMMANDS = ("reconfigure", "simulate", "coverage", "margins", "region", "stability", "demo",
               "model", "sweep")
MARKUP = ("[/]", "[/b]", "[bold]", ":smile:", "[red]x[/red]", "\\[", "[link=x]")


def test_every_subcommand_is_fuzzed() -> None:
    """A new subcommand must be added to SUBCOMMANDS (and so to the fuzz below)."""
    names = {c.name for c in app.registered_commands}
    missing = names - set(SUBCOMMANDS)
    if missing:
        pytest.fail(f"add {sorted(missing)} to SUBCOMMANDS and ARGS in tests/test_fuzz_cli.py")


@pytest.fixture(scope="module")
def small_demo() -> Iterator[None]:
    """``demo`` with two sections (the file writing is what matters here, not the 10 s)."""
    keep = report_mod.SECTIONS
    report_mod.SECTIONS = tuple(s for s in keep if s.id in ("model", "reconfiguration"))
    yield
    report_mod.SECTIONS = keep


# ------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------

def markup_model() -> dict:
    ac = aeroftc.airliner()
    d = ac.to_dict()
    ren = {s: f"{MARKUP[k % len(MARKUP)]}{s}" for k, s in enumerate(ac.surfaces)}
    d["surfaces"] = [ren[s] for s in ac.surfaces]
    d["limits_deg"] = {ren[s]: v for s, v in d["limits_deg"].items()}
    d["states"] = [f"{MARKUP[k % len(MARKUP)]}{s}" for k, s in enumerate(ac.states)]
    d["name"] = "[/b]jet [bold]"
    return d


def markup_loop() -> dict:
    d = aeroftc.lateral_example().to_dict()
    d["channels"] = ["[/b]rud", "[/]ail"]
    d["outputs"] = [f"{MARKUP[k % len(MARKUP)]}{o}" for k, o in enumerate(d["outputs"])]
    d["name"] = "[/]loop[/b]"
    return d


def make_files(folder: Path) -> dict[str, Path]:
    """Good, bad and hostile input files; the dictionary key says what each is."""
    (folder / "[").mkdir(parents=True, exist_ok=True)  # so that ".../[/b]x" is a file name
    ac = aeroftc.airliner()
    out: dict[str, Path] = {}

    def put(key: str, name: str, content: str | bytes) -> None:
        p = folder / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        out[key] = p

    put("model", "model.toml", tomli_w.dumps(ac.to_dict()))
    put("markup_model", "[/b]model.toml", tomli_w.dumps(markup_model()))
    put("loop", "loop.toml", tomli_w.dumps(aeroftc.lateral_example().to_dict()))
    put("markup_loop", "[/]loop.toml", tomli_w.dumps(markup_loop()))
    d = ac.to_dict()
    d["B"][0][0] = 10 ** 400
    put("model_bigint", "big.toml", tomli_w.dumps(d))
    d = ac.to_dict()
    d["A"][1][1] = float("nan")
    put("model_nan", "nan.toml", tomli_w.dumps(d))
    d = ac.to_dict()
    d["B"] = d["B"][:-1]
    put("model_shape", "shape.toml", tomli_w.dumps(d))
    d = ac.to_dict()
    d["limits_deg"]["rudder"] = ["[/b]", "a"]
    put("model_limits", "limits.toml", tomli_w.dumps(d))
    d = ac.to_dict()
    d["limits_deg"]["rudder"] = [True, 5]
    put("model_bool", "bool.toml", tomli_w.dumps(d))
    ld = aeroftc.lateral_example().to_dict()
    ld["delay_s"] = "[/b]"
    put("loop_delay", "delay.toml", tomli_w.dumps(ld))
    ld = aeroftc.lateral_example().to_dict()
    ld["plant"]["A"][0][0] = -(10 ** 400)
    put("loop_bigint", "lbig.toml", tomli_w.dumps(ld))
    ld = aeroftc.lateral_example().to_dict()
    ld["plant"]["B"] = [[1.0], [2.0, 3.0]]
    put("loop_ragged", "ragged.toml", tomli_w.dumps(ld))
    put("latin1", "latin1.toml", "name = 'caf\xe9'\n".encode("latin-1"))
    put("binary", "bin.toml", bytes(range(256)))
    put("empty", "empty.toml", "")
    put("not_toml", "bad.toml", "A = [[1, 2]\n[/b]")
    put("csv", "cmd.csv", "t,stabilizer\n0,0\n1,-5\n2,-5\n")
    put("csv_dup", "dup.csv", "t,stabilizer,stabilizer\n0,0,0\n1,1,1\n")
    put("csv_markup", "[/b]cmd.csv", "t,[/b]x\n0,0\n1,1\n")
    put("csv_nan", "nan.csv", "t,rudder\n0,nan\n1,1e999\n")
    put("csv_latin1", "l1.csv", "t,rudder\n0,0\n1,\xe9\n".encode("latin-1"))
    out["missing"] = folder / "missing.toml"
    out["dir"] = folder
    return out


# ------------------------------------------------------------------------------------------
# user text is never markup
# ------------------------------------------------------------------------------------------

@pytest.fixture(autouse=True)
def _in_a_temporary_folder(tmp_path_factory: pytest.TempPathFactory,
                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Relative outputs (the default ``aeroftc-report``) must land in a scratch folder."""
    monkeypatch.chdir(tmp_path_factory.mktemp("cwd"))


def run(*args: str) -> object:
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res


def assert_one_error_line(res: object) -> None:
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 2, (res.exit_code, res.stdout, res.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.stdout + res.stderr


def test_markup_names_print_verbatim(tmp_path: Path, small_demo: None) -> None:
    files = make_files(tmp_path / "in")
    (tmp_path / "[").mkdir()
    m, lp = files["markup_model"], files["markup_loop"]
    mk = markup_model()
    rud, stab = mk["surfaces"][1], mk["surfaces"][2]     # "[/b]elevator_right", "[bold]..."
    outs = [
        run("reconfigure", "--model", m, "--fail", stab),
        run("reconfigure", "--model", m, "--fail", f"{rud}@0.5", "--method", "within-limits"),
        run("simulate", "--model", m, "--fail", stab, "--reconfig", "selected", "-c",
            f"{rud}:step:1@0.5", "--t-final", "2", "--csv", tmp_path / "[/b]run.csv"),
        run("coverage", "--model", m, "--max-failures", "1"),
        run("margins", "--loop", lp),
        run("region", "--loop", lp, "--k1", "0:2", "--k2", "0:2", "--n", "5",
            "--channels", "[/b]rud,[/]ail", "--methods", "all"),
        run("stability", "--loop", lp),
        run("demo", "--model", m, "--fail", stab, "--out", tmp_path / "[/b]report"),
    ]
    for res in outs:
        assert res.exit_code == 0, (res.stdout, res.stderr)
    flat = [" ".join(r.stdout.split()) for r in outs]
    assert stab in flat[0] and "[/b]jet [bold]" in flat[0]
    assert rud in flat[1]
    assert rud in flat[2] and "[/b]run.csv" in flat[2]
    assert all(s in flat[3] for s in (stab, rud))
    assert "[/b]rud" in flat[4] and "[/]ail" in flat[4]
    assert "[/b]rud" in flat[5] and "[/]loop[/b]" in flat[5]
    assert "[/b]rud" in flat[6] and "[/]loop[/b]" in flat[6]
    assert "[/b]report" in flat[7] and (tmp_path / "[/b]report" / "index.html").exists()
    assert ":smile:" in " ".join(flat)          # never turned into an emoji


def test_error_messages_keep_bracketed_values(tmp_path: Path) -> None:
    """The case of the issue: ``['a', 'b']`` in an error message was eaten by rich."""
    files = make_files(tmp_path)
    res = run("reconfigure", "--model", files["model_limits"], "--fail", "stabilizer")
    assert_one_error_line(res)
    assert "['[/b]', 'a']" in res.stderr and "[lower, upper]" in res.stderr
    for fail in ("[/b]", "[/]", "[bold]x", "[/b]@0.5"):
        res = run("reconfigure", "--fail", fail)
        assert_one_error_line(res)
        assert fail.partition("@")[0] in res.stderr


def test_usage_errors_are_one_line() -> None:
    for args in (["bogus"], ["region", "--k1", "0:1", "--k2", "0:1", "--n", "[/b]"],
                 ["reconfigure"], ["margins", "--skew", "x"], ["stability", "--nope"]):
        assert_one_error_line(run(*args))
    res = run("--help")
    assert res.exit_code == 0 and "reconfigure" in res.stdout


@pytest.mark.parametrize("exc", [MemoryError("Unable to allocate 2.95 GiB for an array with "
                                              "shape (200, 60, 1770) and data type float64"),
                                  aeroftc.errors.ResourceError(
                                      "coverage would need 2.95 GiB [/b]; reduce\n"
                                      "--max-failures")])
def test_memory_errors_are_one_clean_line(monkeypatch: pytest.MonkeyPatch,
                                          exc: BaseException) -> None:
    """The CLI side of the memory section: the library's memory error is one line, exit 2."""
    import sys

    def too_big(*args: object, **kwargs: object) -> None:
        raise exc

    monkeypatch.setattr(sys.modules["aeroftc.coverage"], "coverage", too_big)
    res = run("coverage", "--max-failures", "2")
    assert_one_error_line(res)
    assert ("2.95 GiB" in res.stderr and
            ("--max-failures" in res.stderr if isinstance(exc, AeroftcError)
             else "out of memory" in res.stderr))


def test_a_long_silent_run_shows_a_spinner_until_it_prints() -> None:
    """Every subcommand gets the spinner (started by the command group); it shows after its
    delay on a terminal only and is gone once the command prints."""
    import io
    import threading
    import time

    from rich.console import Console

    from aeroftc.cli import Busy

    buf = io.StringIO()
    busy = Busy(Console(file=buf, force_terminal=True, width=60), "aeroftc x: working…",
                delay=0.05).start()
    time.sleep(0.4)
    busy.stop()
    assert "aeroftc x: working…" in buf.getvalue()
    n = len(buf.getvalue())
    time.sleep(0.2)
    assert len(buf.getvalue()) == n                      # stopped: nothing more is drawn
    quiet = io.StringIO()
    before = threading.active_count()
    busy = Busy(Console(file=quiet, force_terminal=False), "x", delay=0.0).start()
    time.sleep(0.1)
    busy.stop()
    time.sleep(0.05)
    assert quiet.getvalue() == "" and threading.active_count() <= before  # not on a pipe


# ------------------------------------------------------------------------------------------
# the fuzz
# ------------------------------------------------------------------------------------------

HUGE = "9" * 400
NUMBERS = ("0", "-1", "1", "2", "0.5", "1e-320", "1e300", "-1e300", "nan", "inf", "-inf",
           HUGE, "-" + HUGE, "x", "", " ", "[/b]", "1,2", "0x10", "1_0", "١")
TEXT = MARKUP + ("", " ", ",", "@", ":", "é", "\u202e", "a" * 300, "none", "NaN")
FILE_KEYS = ("missing", "dir", "latin1", "binary", "empty", "not_toml")
MODEL_KEYS = ("model", "markup_model", "model_bigint", "model_nan", "model_shape",
              "model_limits", "model_bool") + FILE_KEYS
LOOP_KEYS = ("loop", "markup_loop", "loop_delay", "loop_bigint", "loop_ragged") + FILE_KEYS
CSV_KEYS = ("csv", "csv_dup", "csv_markup", "csv_nan", "csv_latin1", "missing", "binary")
SURFACES = aeroftc.airliner().surfaces


def mix(valid: tuple[str, ...], hostile: tuple[str, ...]) -> st.SearchStrategy[str]:
    """Half valid, half hostile values, so that the runs reach past the first check."""
    return st.one_of(st.sampled_from(valid), st.sampled_from(hostile))


def fail_spec() -> st.SearchStrategy[str]:
    item = st.one_of(st.sampled_from(SURFACES), st.sampled_from(TEXT),
                     st.builds(lambda s, f: f"{s}@{f}", st.sampled_from(SURFACES),
                               st.sampled_from(NUMBERS)))
    return st.one_of(st.sampled_from(("stabilizer", "rudder", "elevator_left,aileron_right",
                                      "rudder@0.5")),
                     st.lists(item, min_size=1, max_size=3).map(",".join))


def command_spec(files: dict[str, Path]) -> st.SearchStrategy[str]:
    kinds = st.sampled_from(("step:-5@1", "pulse:2:0.5@0.2", "doublet:1:0.3", "ramp:3:1",
                             "sine:1:0.5", "sine:1:1e300", "step:nan", "step:" + HUGE,
                             "step", "bogus:1", "step:1@-1", "pulse:1:0", "step:1@1e999"))
    plain = st.builds(lambda c, k: f"{c}:{k}", st.sampled_from(SURFACES + MARKUP), kinds)
    table = st.builds(lambda c, k: f"{c}:table:{files[k]}", st.sampled_from(SURFACES),
                      st.sampled_from(CSV_KEYS))
    csvf = st.builds(lambda k: f"csv:{files[k]}", st.sampled_from(CSV_KEYS))
    valid = st.sampled_from(("stabilizer:step:-5@1", "rudder:doublet:2:0.5@0.2",
                             f"stabilizer:table:{files['csv']}", f"csv:{files['csv']}"))
    return st.one_of(valid, plain, table, csvf, st.sampled_from(TEXT))


def output_path(folder: Path) -> st.SearchStrategy[str]:
    names = st.sampled_from(("out.png", "[/b].svg", "o.pdf", "x.csv", "[/]x.csv", "o.txt",
                             "no/such/dir/x.png", "", "existing.csv", "."))
    return names.map(lambda n: n if n in ("", ".") else str(folder / n))


def options(draw: st.DrawFn, spec: dict[str, st.SearchStrategy[str] | None]) -> list[str]:
    """Each option given (drawn value; None = a flag) or left out, in random order."""
    args: list[str] = []
    for opt, strat in spec.items():
        if draw(st.booleans()):
            args += [opt] if strat is None else [opt, draw(strat)]
    return args


def arguments(cmd: str, files: dict[str, Path], out: Path) -> Callable[[st.DrawFn], list[str]]:
    """``build(draw)``: the arguments of one hostile ``aeroftc CMD`` run."""
    num = mix(("1", "2", "0.5", "4"), NUMBERS)
    model = mix(("model", "markup_model"), MODEL_KEYS).map(lambda k: str(files[k]))
    loop = mix(("loop", "markup_loop"), LOOP_KEYS).map(lambda k: str(files[k]))
    json_flag: dict[str, None] = {"--json": None}

    def build(draw: st.DrawFn) -> list[str]:
        if cmd == "reconfigure":
            return ["--fail", draw(fail_spec())] + options(draw, {
                "--model": model, "--mu-max": num, "--eps-max": num,
                "--method": st.sampled_from(("tsvd", "front", "within-limits", "[/b]", "")),
                "--envelope": num, "--failed-envelope": num, **json_flag})
        if cmd == "simulate":
            return ["--command", draw(command_spec(files)), "--t-final",
                    draw(mix(("2", "1"), ("0", "-1", "nan", "inf", "1e300", "x", HUGE,
                                          "0.001")))] + options(draw, {
                "--model": model, "--fail": fail_spec(),
                "--reconfig": mix(("none", "pinv", "selected", "xi=2"),
                                  ("xi=99", "xi=-1", "xi=" + HUGE, "xi=x", "[/b]")),
                "--dt": mix(("0.01", "0.05"), ("0", "-1", "nan", "1e-300", "0.3", HUGE)),
                "--csv": output_path(out), "--plot": output_path(out), "--force": None,
                **json_flag})
        if cmd == "coverage":
            return ["--max-failures", draw(mix(("1", "2"), ("0", "-1", "9", HUGE, "x",
                                                            "[/]")))] + options(draw, {
                "--model": model, "--mu-max": num, "--eps-max": num, "--eps-max-rel": num,
                "--value": st.sampled_from(("worst_ratio", "mu", "eps", "[/b]")),
                "--max-memory": mix(("8", "0.5", "1e-9"), NUMBERS),
                "--csv": output_path(out), "--plot": output_path(out), "--force": None,
                **json_flag})
        if cmd == "margins":
            return options(draw, {"--loop": loop, "--skew": num,
                                  "--at": st.sampled_from(("input", "output", "both", "[/b]")),
                                  **json_flag})
        if cmd == "region":
            rng = st.one_of(st.sampled_from(("0:2", "-1:3", "0.5:1.5")),
                            st.builds(lambda a, b: f"{a}:{b}", num, num),
                            st.sampled_from(("2:0", "[/b]", "")))
            return ["--k1", draw(rng), "--k2", draw(rng), "--n",
                    draw(mix(("3", "5", "9"), ("0", "1", "-4", HUGE, "x")))] + options(
                draw, {"--loop": loop,
                       "--channels": st.sampled_from(("0,1", "1,0", "0,0", "rudder,aileron",
                                                      "[/b]rud,[/]ail", "5,1", "x", ",")),
                       "--methods": st.sampled_from(("none", "all", "poles", "[/b]", "poles,,")),
                       "--plot": output_path(out), "--force": None, **json_flag})
        if cmd == "stability":
            return options(draw, {"--loop": loop,
                                  "--gains": st.sampled_from(("1,1", "2,0.5", "0,0", "nan,1",
                                                              HUGE + ",1", "1", "[/b]", "1,1,1")),
                                  **json_flag})
        if cmd == "model":
            return ["--jsbsim", draw(mix(("737", "MD11"), ("no_such_plane", "", "../737",
                                                        "[/b]", "737/../..", "a" * 300))),
                    "--altitude", draw(mix(("30000", "10000"), NUMBERS))] + options(draw, {
                "--mach": mix(("0.78", "0.5"), NUMBERS), "--kcas": mix(("250",), NUMBERS),
                "--gamma": num, "--flaps": mix(("0", "0.5"), NUMBERS),
                "--effectors": st.sampled_from(("elevator,rudder", "[/b]", ",", "nope")),
                "--augmented": None, "--out": output_path(out), "--force": None,
                **json_flag})
        if cmd == "sweep":
            grid = st.sampled_from(("10000:30000:2", "20000", "1,2", "3:1:2", "0:1:0", "x",
                                    "[/b]", "", "1e300:1e301:2", HUGE))
            mgrid = st.sampled_from(("0.5:0.8:2", "0.7", "nan", "-1", "[/]", "0.5,0.5"))
            src = draw(st.sampled_from((["--synthetic"], ["--model", draw(model)],
                                        ["--jsbsim", "[/b]"], [])))
            return src + ["--serial", "--altitude", draw(grid), "--mach", draw(mgrid),
                          "--failures", draw(st.sampled_from(
                              ("single", "stabilizer", "rudder+[/b]", "", "bogus", "double")))
                          ] + options(draw, {"--out": output_path(out), "--csv": output_path(out),
                                             "--plot": output_path(out), "--force": None,
                                             **json_flag})
        assert cmd == "demo"
        return options(draw, {"--out": st.sampled_from(("", " ", "[/b]rep", "existing.csv",
                                                        "no/such", "rep")).map(
                                  lambda n: n if not n.strip() else str(out / n)),
                              "--force": None, "--model": model, "--fail": fail_spec(),
                              "--loop": loop, "--svg": None})

    return build


class Hang(BaseException):
    """Raised by the per-case alarm."""


def _alarm(signum: int, frame: object) -> None:
    raise Hang("the command ran past its time limit")


@pytest.fixture(scope="module")
def fuzz_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Path], Path]:
    root = tmp_path_factory.mktemp("fuzz")
    files = make_files(root / "in")
    out = root / "out"
    (out / "[").mkdir(parents=True)
    (out / "existing.csv").write_text("the user's file\n")
    return files, out


@pytest.mark.parametrize("cmd", SUBCOMMANDS)
def test_fuzz_subcommand(cmd: str, fuzz_files: tuple[dict[str, Path], Path],
                         small_demo: None) -> None:
    files, out = fuzz_files

    build = arguments(cmd, files, out)

    @settings(max_examples=15 if cmd != "demo" else 8, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck), database=None)
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        args = build(data.draw)
        (out / "existing.csv").write_text("the user's file\n")
        old = signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(20)
        try:
            res = runner.invoke(app, [cmd, *args])
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)
        shown = f"aeroftc {cmd} {args!r}\nexit {res.exit_code}\n{res.stdout}\n{res.stderr}"
        assert res.exception is None or isinstance(res.exception, SystemExit), shown
        assert "Traceback" not in res.stdout + res.stderr, shown
        assert res.exit_code in (0, 2), shown
        if res.exit_code == 2:
            lines = res.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), shown
        elif "--json" in args:
            json.loads(res.stdout)                      # exactly one JSON object
        assert (out / "existing.csv").read_text() == "the user's file\n" or "--force" in args

    check()
