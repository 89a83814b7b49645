"""The Python package against the command line it shares its engine with: the same
report bit for bit, the same sweep, the exported matrices, overrides, errors, Ctrl-C.

The `floquet` binary is $FLOQUET_BIN, else the workspace's target/release/floquet
(`cargo build --release` makes it)."""

import json
import os
import pathlib
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import floquet

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("FLOQUET_BIN", str(ROOT / "target" / "release" / "floquet"))


def cli(*args):
    assert os.path.exists(BIN), f"{BIN}: build it with `cargo build --release` or set FLOQUET_BIN"
    return subprocess.run([BIN, *args], capture_output=True, text=True)


def cli_json(tmp_path, *args):
    out = tmp_path / "cli.json"
    p = cli(*args, "--json", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text()), out.read_text()


def without_timing(report):
    r = dict(report)
    r.pop("timing")
    return r


@pytest.mark.parametrize(
    "case", ["hover-flap", "paper-q3-e5-h1", "tandem", "ground-resonance-q4"]
)
def test_the_report_is_the_command_lines_bit_for_bit(tmp_path, case):
    want, _ = cli_json(tmp_path, "analyze", case, "--workers", "0")
    r = floquet.analyze(case)
    got = json.loads(r.to_json())
    # Everything but the clock: every number parsed back is the same double.
    assert without_timing(got) == without_timing(want)
    assert r.controls == dict(zip(want["trim"]["control_names"], want["trim"]["controls"]))
    assert r.trim_converged and r.iterations == want["trim"]["iterations"]
    # The arrays are the report's numbers.
    z = np.array([complex(*m["eigenvalue"]) for m in want["stability"]["modes"]])
    assert np.array_equal(r.eigenvalues, z)
    assert r.right_vectors.shape == (len(z), len(z))
    assert r.state_names == want["trim"]["state_names"]


def test_threads_give_the_same_numbers():
    a = floquet.analyze("paper-q3-e5-h1", workers=0)
    b = floquet.analyze("paper-q3-e5-h1", workers=2)
    assert without_timing(json.loads(a.to_json())) | {"workers": 0} == without_timing(
        json.loads(b.to_json())
    ) | {"workers": 0}
    assert np.array_equal(a.monodromy, b.monodromy)


def test_the_eftm_has_the_reported_eigenvalues_and_the_exported_files_agree(tmp_path):
    # No controls: the Newton Jacobian is Phi11 - P = P (EFTM - I), so the report's
    # condition number (Eq. 32) is that of EFTM - I.
    d = tmp_path / "export"
    report, _ = cli_json(tmp_path, "analyze", "ground-resonance-q4", "--workers", "0",
                         "--export", str(d))
    eftm = np.load(d / "eftm.npy")
    n = eftm.shape[0]
    z = np.linalg.eigvals(eftm)
    reported = np.array([complex(*m["eigenvalue"]) for m in report["stability"]["modes"]])
    for w in reported:
        assert np.min(np.abs(z - w)) < 1e-12
    mult = np.load(d / "multipliers.npy")
    assert np.allclose(mult, reported ** report["stability"]["symmetry_order"], rtol=0, atol=1e-12)
    cond = np.linalg.cond(eftm - np.eye(n))
    assert abs(cond / report["trim"]["jacobian_condition"] - 1) < 1e-9
    # The package's arrays are the files'.
    r = floquet.analyze("ground-resonance-q4")
    assert np.array_equal(r.eftm, eftm)
    assert np.array_equal(r.monodromy, np.load(d / "monodromy.npy"))
    assert np.array_equal(r.right_vectors, np.load(d / "right_vectors.npy"))
    assert np.array_equal(r.left_vectors, np.load(d / "left_vectors.npy"))
    assert json.loads((d / "state_names.json").read_text()) == r.state_names
    # Left and right vectors: y^T x = 1, F x = z x.
    x, y = r.right_vectors, r.left_vectors
    assert np.allclose(np.sum(x * y, axis=0), 1, atol=1e-10)
    assert np.allclose(eftm @ x, x * r.eigenvalues, atol=1e-11)


def test_linearization_at_zero_is_the_jacobian_at_the_trim():
    r = floquet.analyze("hover-flap", linearization=3)
    assert r.a_matrices.shape == (3, 6, 6)
    assert r.a_matrices_exact is True
    # Hover, identical blades: the orbit is axisymmetric, A(psi) the same at every
    # azimuth after the blade shift, and flap-only blades uncoupled: each blade block
    # [[0, 1], [-P^2 + ..., -gamma/8]] has trace -gamma/8 = -0.625 (gamma = 5).
    for a in r.a_matrices:
        for b in range(3):
            blk = a[2 * b:2 * b + 2, 2 * b:2 * b + 2]
            assert abs(np.trace(blk) + 0.625) < 1e-12


def test_overrides_are_the_case_with_the_key_set(tmp_path):
    case = floquet.load_case("hover-flap", **{"blade.lock_number": 6.0})
    assert "lock_number = 6.0" in case.text
    same = floquet.load_case("hover-flap", blade__lock_number=6.0)
    assert same.text == case.text
    f = tmp_path / "hover6.toml"
    f.write_text(case.text)
    want, _ = cli_json(tmp_path, "analyze", str(f), "--workers", "0")
    got = json.loads(floquet.analyze(str(f)).to_json())
    assert without_timing(got) == without_timing(want)
    # gamma/16 = 0.375: the closed-form damping of the hover flap modes.
    assert abs(floquet.analyze(case).modes[0]["damping"] + 0.375) < 1e-8


def test_errors_name_the_key():
    with pytest.raises(floquet.CaseError) as e:
        floquet.load_case("hover-flap", **{"blade.lock_numbr": 6.0})
    assert "lock_numbr" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(floquet.CaseError, match="no such file"):
        floquet.load_case("no-such-case")
    with pytest.raises(floquet.CaseError, match="theory"):
        floquet.analyze("hover-flap", theory="fastest")
    with pytest.raises(floquet.CaseError, match="--rtol"):
        floquet.analyze("hover-flap", rtol=1e-8)
    with pytest.raises(floquet.CaseError, match="workers"):
        floquet.analyze("hover-flap", workers=-1)
    with pytest.raises(floquet.CaseError, match="classical"):
        floquet.analyze("ground-resonance-one-damper", theory="fast")


def test_a_trim_that_fails_raises_with_its_diagnosis():
    case = floquet.load_case("paper-q3-e5-h1", **{"newton.max_iterations": 2})
    with pytest.raises(floquet.TrimError) as e:
        floquet.analyze(case)
    err = e.value
    assert "did not converge" in str(err)
    assert not err.result.trim_converged and err.result.iterations >= 2
    assert err.diagnosis is not None and err.result.modes == []


def test_a_sweep_is_the_command_lines(tmp_path):
    want, _ = cli_json(tmp_path, "sweep", "ground-resonance-q4", "--workers", "0",
                       "--set", "body.x.frequency=0.6,0.7,0.8")
    s = floquet.sweep("ground-resonance-q4", "body.x.frequency", np.array([0.6, 0.7, 0.8]))
    assert json.loads(s.to_json()) == want
    assert s.damping.shape == (3, len(s.tracks))
    assert list(s.values) == [0.6, 0.7, 0.8]
    # Each point's least-damped mode is the one the single analysis finds there.
    one = floquet.analyze(floquet.load_case("ground-resonance-q4", **{"body.x.frequency": 0.7}))
    assert np.nanmax(s.damping[1]) == max(m["damping"] for m in one.modes)


def test_ctrl_c_stops_a_run():
    def interrupt():
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt).start()
    t0 = time.time()
    with pytest.raises(KeyboardInterrupt):
        floquet.analyze("paper-q4-e10-h19")
    # The run stops before its next chunk of columns, not at the end of a Jacobian.
    assert time.time() - t0 < 2.0


def test_ctrl_c_keeps_a_sweeps_finished_points():
    def interrupt():
        time.sleep(1.5)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt).start()
    values = [0.05 + 0.01 * k for k in range(60)]
    with pytest.raises(KeyboardInterrupt) as e:
        floquet.sweep("paper-q3-e5-h1", "flight.advance_ratio", values)
    r = e.value.result
    assert 1 <= len(r.points) < len(values)
    assert list(r.values) == values[: len(r.points)]


def test_the_gil_is_released_during_a_run():
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(1)
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    floquet.analyze("paper-q3-e5-h1")
    done.set()
    t.join()
    assert len(ticks) > 20


def test_cases_lists_every_shipped_file():
    names = {c["name"] for c in floquet.cases()}
    shipped = {p.stem for p in (ROOT / "cases").glob("*.toml")}
    assert names == shipped
    assert floquet.load_case("paper-q3-e5-h1").label == "paper-q3-e5-h1"


def test_the_krylov_paths_are_the_command_lines(tmp_path):
    want, _ = cli_json(tmp_path, "analyze", "paper-q3-e5-h1", "--workers", "0",
                       "--solver", "krylov", "--modes", "4")
    r = floquet.analyze("paper-q3-e5-h1", solver="krylov", modes=4)
    got = json.loads(r.to_json())
    assert without_timing(got) == without_timing(want)
    assert got["newton"]["solver"] == "krylov" and got["stability"]["method"] == "krylov"
    assert got["stability"]["bound"] is not None
    # The modes computed only: n × k vectors, no formed monodromy.
    assert r.right_vectors.shape == (len(r.state_names), len(r.eigenvalues))
    assert len(r.eigenvalues) < len(r.state_names)
    with pytest.raises(floquet.CaseError):
        floquet.analyze("hover-flap", modes=0)
