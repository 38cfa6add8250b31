"""Envelope sweeps (aeroftc.envelope): conditions × failure sets on Dask, resumable Zarr stores.

Dask tests run on one LocalCluster of two worker processes (module fixture); grids are tiny.
The models are the synthetic dynamic-pressure family ``scaled_airliner`` (one condition of the
grids, 40,000 ft at Mach 0.3, is below its trim limit: "untrimmable").
"""

from __future__ import annotations

import importlib.machinery
import os
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import aeroftc
from aeroftc.envelope import SweepError, open_sweep, scaled_airliner, sweep, sweep_csv

ALT = [5000.0, 40000.0]
MACH = [0.3, 0.8]
SETS = ["stabilizer", "rudder", "elevator_left+elevator_right", "spoiler_left"]


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=":0")
    cl = distributed.Client(cluster)
    yield cl
    cl.close()
    cluster.close()


@pytest.fixture(scope="module")
def serial():
    return sweep(scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS,
                 controller=aeroftc.airliner_controller(), client="serial")


@pytest.fixture(scope="module")
def serial_open_loop():
    """The same sweep without the (slower) closed-loop analysis."""
    return sweep(scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS, client="serial")


def assert_same(a, b):
    assert set(a.data_vars) == set(b.data_vars)
    for v in a.data_vars:
        assert a[v].dims == b[v].dims, v
        np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)   # nan == nan
    for c in ("altitude", "mach", "failure"):
        np.testing.assert_array_equal(a[c].values, b[c].values)


def test_serial_sweep_matches_the_analyses_called_directly(serial):
    ds = serial
    assert ds.sizes == {"altitude": 2, "mach": 2, "failure": 4}
    assert ds["done"].values.all()
    for h in ALT:
        for m in MACH:
            cell = ds.sel(altitude=h, mach=m)
            if (h, m) == (40000.0, 0.3):
                continue
            model = scaled_airliner(h, m)
            for fs in SETS:
                names = fs.split("+")
                c = cell.sel(failure=fs)
                rec = aeroftc.reconfigure(model, names)
                assert int(c["rank"]) == rec.rank
                if rec.selected is None:
                    assert int(c["compensable"]) == 0 and np.isnan(float(c["eps"]))
                else:
                    assert int(c["selected_xi"]) == rec.selected.xi
                    assert float(c["eps"]) == pytest.approx(rec.selected.eps, rel=1e-12)
                    assert float(c["mu"]) == pytest.approx(rec.selected.mu, rel=1e-12)
                    assert int(c["within_limits"]) == int(rec.selected.within_limits)
                    loop = aeroftc.reconfigured_loop(model, aeroftc.airliner_controller(),
                                                     rec.selected.H, failed=names)
                    dm = aeroftc.disk_margins(loop)
                    assert int(c["stable"]) == int(dm.stable)
                    # to rounding, not bit for bit (the frequency-response engine once
                    # depended on what the process had cached: a 1-ulp difference;
                    # lti._modal_ok no longer asks the cache)
                    assert float(c["disk_margin"]) == pytest.approx(dm.multiloop.alpha,
                                                                    rel=1e-12)
                con = aeroftc.reconfigure_within_limits(model, names)
                assert float(c["constrained_eps"]) == pytest.approx(con.eps, rel=1e-12)
                assert int(c["constrained_ok"]) == 1


def test_untrimmable_condition_is_recorded_not_fatal(serial):
    c = serial.sel(altitude=40000.0, mach=0.3)
    assert int(c["trimmed"]) == 0 and int(c["done"]) == 1
    assert "untrimmable" in str(c["status"].values)
    assert np.isnan(c["eps"].values).all() and (c["compensable"].values == -1).all()
    assert (serial["trimmed"].values.sum()) == 3
    assert str(serial.sel(altitude=5000.0, mach=0.8)["status"].values) == "ok"


def test_dask_sweep_equals_serial_exactly(client, serial, tmp_path):
    links = []
    ds = sweep(scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS,
               controller=aeroftc.airliner_controller(), client=client, store=tmp_path / "s.zarr",
               batch_size=1, dashboard=links.append)
    assert_same(ds, serial)
    assert links and links[0].startswith("http")
    assert_same(open_sweep(tmp_path / "s.zarr"), serial)


@dataclass(frozen=True)
class KillWorkerOnce:
    """A provider that kills the worker process running it, once, at one condition."""

    marker: str
    at: tuple[float, float]

    def __call__(self, h: float, m: float) -> aeroftc.Aircraft:
        if (h, m) == self.at and not os.path.exists(self.marker):
            Path(self.marker).touch()
            os._exit(1)                          # the worker dies mid-task
        return scaled_airliner(h, m)


def test_worker_killed_mid_sweep_completes_with_the_same_result(client, serial_open_loop,
                                                               tmp_path):
    prov = KillWorkerOnce(str(tmp_path / "killed"), (5000.0, 0.8))
    ds = sweep(prov, altitude_ft=ALT, mach=MACH, failures=SETS, client=client,
               store=tmp_path / "k.zarr", batch_size=1)
    assert (tmp_path / "killed").exists()            # a worker really was killed
    assert_same(ds, serial_open_loop)


class Interrupt(Exception):
    pass


def test_interrupted_sweep_resumes_and_computes_only_what_is_missing(client, serial_open_loop,
                                                                     tmp_path):
    serial = serial_open_loop
    store = tmp_path / "r.zarr"
    kw = dict(altitude_ft=ALT, mach=MACH, failures=SETS, client=client, store=store,
              batch_size=1)

    def stop(done: int, total: int) -> None:
        if done >= 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep(scaled_airliner, progress=stop, **kw)
    part = open_sweep(store)
    n_done = int(part["done"].values.sum())
    assert 2 <= n_done < 4
    for i, j in zip(*np.nonzero(part["done"].values), strict=True):   # what is there is right
        for v in serial.data_vars:
            np.testing.assert_array_equal(part[v].values[i, j], serial[v].values[i, j])
    seen = []
    ds = sweep(scaled_airliner, progress=lambda d, t: seen.append(t), **kw)
    assert seen and seen[-1] == 4 - n_done                 # only the missing conditions
    assert_same(ds, serial)
    again = sweep(scaled_airliner, **kw)                   # nothing left: nothing computed
    assert '"computed": 0' in again.attrs["aeroftc_sweep_run"]


def test_store_made_with_other_settings_is_refused(tmp_path):
    store = tmp_path / "m.zarr"
    sweep(scaled_airliner, altitude_ft=[20000.0], mach=[0.6], failures="single",
          client="serial", store=store)
    before = sorted((p, p.stat().st_mtime_ns) for p in store.rglob("*"))
    with pytest.raises(SweepError, match="other settings.*mach"):
        sweep(scaled_airliner, altitude_ft=[20000.0], mach=[0.6, 0.7], failures="single",
              client="serial", store=store)
    with pytest.raises(SweepError, match="other settings.*failures"):
        sweep(scaled_airliner, altitude_ft=[20000.0], mach=[0.6], failures="double",
              client="serial", store=store)
    with pytest.raises(SweepError, match="other settings.*provider"):
        sweep(scaled_airliner, altitude_ft=[20000.0], mach=[0.6], failures="single",
              client="serial", store=store, provider_id="another family")
    assert sorted((p, p.stat().st_mtime_ns) for p in store.rglob("*")) == before
    (tmp_path / "notours").mkdir()
    with pytest.raises(SweepError, match="not"):
        sweep(scaled_airliner, altitude_ft=[20000.0], mach=[0.6], client="serial",
              store=tmp_path / "notours")


def test_models_from_toml_files_per_condition(tmp_path, serial_open_loop):
    serial = serial_open_loop
    paths = {}
    for h in ALT:
        for m in MACH:
            if (h, m) != (40000.0, 0.3):
                p = tmp_path / f"m{h:g}_{m:g}.toml"
                aeroftc.save_model(scaled_airliner(h, m), p)
                paths[(h, m)] = str(p)
    ds = sweep(paths, altitude_ft=ALT, mach=MACH, failures=SETS, client="serial")
    for v in serial.data_vars:
        if v != "status":
            np.testing.assert_array_equal(ds[v].values, serial[v].values, err_msg=v)
    assert "no model given" in str(ds.sel(altitude=40000.0, mach=0.3)["status"].values)


def test_jsbsim_name_goes_to_from_jsbsim_in_the_worker(monkeypatch):
    calls = []
    fake = types.ModuleType("aeroftc.jsbsim_model")
    fake.__spec__ = importlib.machinery.ModuleSpec("aeroftc.jsbsim_model", None)

    def from_jsbsim(aircraft, *, altitude_ft, mach=None, kcas=None, gamma_deg=0.0):
        calls.append((aircraft, altitude_ft, mach, kcas, gamma_deg))
        if altitude_ft > 30000:
            raise aeroftc.ModelError("Trim Failed")
        return scaled_airliner(altitude_ft, mach)

    fake.from_jsbsim = from_jsbsim
    monkeypatch.setitem(sys.modules, "aeroftc.jsbsim_model", fake)
    ds = sweep("737", altitude_ft=[20000, 40000], mach=[0.6], failures=["rudder"],
               client="serial", jsbsim_options={"gamma_deg": 0.0})
    assert ("737", 20000.0, 0.6, None, 0.0) in calls
    assert ds["trimmed"].values.ravel().tolist() == [1, 0]
    assert "Trim Failed" in str(ds["status"].values[1, 0])


def test_real_jsbsim_sweep_matches_from_jsbsim_and_reconfigure():
    """A JSBSim name is trimmed and linearised per condition; an untrimmable one is recorded."""
    from aeroftc.jsbsim_model import from_jsbsim

    alts, machs = [30000.0], [0.2, 0.78]           # M0.2 at FL300: below the 737 stall speed
    ds = sweep("737", altitude_ft=alts, mach=machs, failures=["rudder", "elevator"],
               client="serial")
    assert int(ds.sel(altitude=30000.0, mach=0.2)["trimmed"]) == 0
    cell = ds.sel(altitude=30000.0, mach=0.78)
    assert int(cell["trimmed"]) == 1
    model = from_jsbsim("737", altitude_ft=30000.0, mach=0.78)
    for fs in ("rudder", "elevator"):
        rec = aeroftc.reconfigure(model, fs)
        c = cell.sel(failure=fs)
        assert int(c["rank"]) == rec.rank
        if rec.selected is not None:
            assert float(c["eps"]) == pytest.approx(rec.selected.eps, rel=1e-9)
            assert float(c["mu"]) == pytest.approx(rec.selected.mu, rel=1e-9)


def test_bad_requests_are_clear_errors():
    with pytest.raises(SweepError, match="exactly one of mach= and kcas="):
        sweep(scaled_airliner, altitude_ft=[1000], client="serial")
    with pytest.raises(SweepError, match="ascending"):
        sweep(scaled_airliner, altitude_ft=[2000, 1000], mach=0.5, client="serial")
    with pytest.raises(SweepError, match="unknown surface 'flap'"):
        sweep(scaled_airliner, altitude_ft=[20000], mach=0.6, failures=["flap"],
              client="serial")
    with pytest.raises(SweepError, match="needs a controller"):
        sweep(scaled_airliner, altitude_ft=[20000], mach=0.6, analyses=["closed_loop"],
              client="serial")
    with pytest.raises(SweepError, match="no condition of the sweep gave a model"):
        sweep(scaled_airliner, altitude_ft=[40000], mach=0.3, client="serial")


def test_csv_of_a_slice(serial, tmp_path):
    text = sweep_csv(serial, tmp_path / "s.csv", failure="stabilizer")
    lines = text.strip().splitlines()
    assert lines[0].startswith("altitude,mach") and len(lines) == 1 + 4
    assert (tmp_path / "s.csv").read_text() == text
    with pytest.raises(SweepError, match="file exists"):
        sweep_csv(serial, tmp_path / "s.csv", failure="stabilizer")
    with pytest.raises(SweepError, match="cannot select"):
        sweep_csv(serial, failure="nope")


# -- the CLI -------------------------------------------------------------------------------

def test_cli_sweep_serial_json_store_csv_plot_and_resume(tmp_path):
    import json

    from typer.testing import CliRunner

    from aeroftc.cli import app

    runner = CliRunner()
    store = tmp_path / "cli.zarr"
    args = ["sweep", "--synthetic", "--altitude", "5000,40000", "--mach", "0.3:0.8:2",
            "--failures", "stabilizer;rudder", "--serial", "--out", str(store)]
    res = runner.invoke(app, args + ["--json", "--csv", str(tmp_path / "s.csv"),
                                     "--plot", str(tmp_path / "s.png")])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["conditions"] == 4 and obj["untrimmable"] == 1
    ds = sweep(scaled_airliner, altitude_ft=[5000, 40000], mach=[0.3, 0.8],
               failures=["stabilizer", "rudder"], client="serial")
    for row, f in zip(obj["failures"], ["stabilizer", "rudder"], strict=True):
        assert row["failure"] == f
        assert row["within_limits"] == int((ds["within_limits"].sel(failure=f) == 1).sum())
    assert (tmp_path / "s.csv").exists() and (tmp_path / "s.png").stat().st_size > 0
    again = runner.invoke(app, args + ["--json"])            # resumed: nothing left to compute
    assert again.exit_code == 0 and json.loads(again.stdout)["run"]["computed"] == 0
    other = runner.invoke(app, args[:5] + ["0.3,0.6"] + args[6:])   # another Mach grid
    assert other.exit_code == 2 and "other settings" in other.stderr
    both = runner.invoke(app, ["sweep", "--synthetic", "--jsbsim", "737"])
    assert both.exit_code == 2 and "exactly one model source" in both.stderr
    bad = runner.invoke(app, ["sweep", "--synthetic", "--altitude", "1:2:x", "--mach", "0.5"])
    assert bad.exit_code == 2 and "START:STOP:COUNT" in bad.stderr


def test_cli_sweep_model_manifest(tmp_path):
    from typer.testing import CliRunner

    from aeroftc.cli import app

    lines = []
    for h, m in [(5000.0, 0.3), (5000.0, 0.8)]:
        aeroftc.save_model(scaled_airliner(h, m), tmp_path / f"c{h:g}_{m:g}.toml")
        lines.append(f'[[condition]]\naltitude_ft = {h}\nmach = {m}\nmodel = "c{h:g}_{m:g}.toml"\n')
    (tmp_path / "family.toml").write_text("\n".join(lines))
    res = CliRunner().invoke(app, ["sweep", "--model", str(tmp_path / "family.toml"),
                                   "--failures", "rudder", "--serial", "--json"])
    assert res.exit_code == 0, res.output
    import json

    assert json.loads(res.stdout)["trimmed"] == 2


def test_the_all_failed_set_is_recorded_not_compensable():
    every = "+".join(aeroftc.airliner().surfaces)
    ds = sweep(scaled_airliner, altitude_ft=[20000], mach=[0.6], failures=[every, "rudder"],
               client="serial")
    ds = ds.isel(altitude=0, mach=0)
    c = ds.sel(failure=every)
    assert int(c["compensable"]) == 0 and int(c["rank"]) == 0
    assert np.isnan(float(c["constrained_eps"])) and np.isfinite(
        float(ds.sel(failure="rudder")["constrained_eps"]))
    assert int(c["constrained_ok"]) == -1 and int(ds.sel(failure="rudder")["constrained_ok"]) == 1


def odd_family(h: float, m: float) -> aeroftc.Aircraft:
    """The synthetic family, except one condition whose model has other surfaces."""
    if h > 30000:
        return aeroftc.Aircraft(A=-np.eye(2), B=np.eye(2), surfaces=("a", "b"))
    return scaled_airliner(h, m)


def test_a_model_with_other_surfaces_is_recorded_not_mixed():
    ds = sweep(odd_family, altitude_ft=[20000, 35000], mach=[0.6], failures=["rudder"],
               client="serial")
    assert ds["trimmed"].values.ravel().tolist() == [1, 0]
    assert "other" not in str(ds["status"].values[0, 0])
    assert "has surfaces a, b" in str(ds["status"].values[1, 0])


def test_the_arrays_of_a_serial_sweep_are_its_dataset_without_xarray(serial):
    """The report's envelope section reads the sweep's numpy arrays (envelope._sweep with
    as_arrays=True, no xarray import): the same values, dims and coordinates as the Dataset."""
    from aeroftc.envelope import _sweep

    sw = _sweep(scaled_airliner, altitude_ft=ALT, mach=MACH, failures=SETS,
                controller=aeroftc.airliner_controller(), client="serial", as_arrays=True)
    ds = sw.to_dataset()
    assert ds.attrs.keys() == serial.attrs.keys()
    for k in ("aeroftc_sweep_settings", "aeroftc_sweep_fingerprint", "aeroftc_sweep_format"):
        assert ds.attrs[k] == serial.attrs[k]
    assert ds.drop_attrs().identical(serial.drop_attrs())
    view = sw.view()
    assert sw.failures == [str(f) for f in serial["failure"].values]
    assert set(view.data_vars) == set(serial.data_vars)
    assert set(view.coords) == set(serial.coords)
    assert dict(view.dims) == dict(serial.sizes)
    for name in (*serial.data_vars, *serial.coords):
        assert name in view
        assert view[name].dims == serial[name].dims, name
        assert view[name].values.dtype == serial[name].values.dtype, name
        np.testing.assert_array_equal(view[name].values, serial[name].values, err_msg=name)
    cell, ref = view.sel(failure="rudder"), serial.sel(failure="rudder")
    for name in serial.data_vars:
        assert cell[name].dims == ref[name].dims, name
        np.testing.assert_array_equal(cell[name].values, ref[name].values, err_msg=name)
    with pytest.raises(KeyError):
        view.sel(failure="no such failure")


def test_the_report_envelope_section_imports_no_xarray():
    import subprocess

    code = ("import sys; from aeroftc.report._build import _build_one, _default_loop, _face; "
            "from aeroftc.report._model import DemoInput; from aeroftc import airliner; "
            "spec = [s for s in _face().SECTIONS if s.id == 'envelope'][0]; "
            "inp = DemoInput(aircraft=airliner(), failed='stabilizer', loop=_default_loop(), "
            "builtin=True, default_loop=True); sec = _build_one(spec, inp); "
            "assert sec.skipped is None, sec.skipped; "
            "print(sorted(m for m in ('xarray', 'pandas', 'dask') if m in sys.modules))")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True, timeout=300)
    assert out.stdout.strip() == "[]"
