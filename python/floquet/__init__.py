"""Trim and stability of rotors and rotorcraft by fast Floquet theory.

The Rust engine of the ``floquet`` command runs inside this module (no subprocess): the
same case files, the same checks, the same report (``Result.to_json()`` is what
``floquet analyze --json`` writes) and the same numbers, bit for bit.

>>> import floquet
>>> r = floquet.analyze("paper-q3-e5-h1")            # the paper's smallest rotor model (M = 94)
>>> r.controls["collective"]                         # rad
>>> r.modes[0]["label"], r.modes[0]["damping"]       # least damped first
>>> s = floquet.sweep("ground-resonance-q4", "body.x.frequency", [0.5, 0.6, 0.7])
>>> s.damping                                        # points x tracks

Cases are TOML files (docs/cases.md), built-in names (``floquet.cases()``) or TOML text.
Errors raise :class:`CaseError` (a ``ValueError``: the message names the file, the key
and what was expected), :class:`TrimError` (Newton did not converge; ``.result`` holds
the last iterate's report and ``.diagnosis`` why), :class:`NumericalError` (an
integration went non-finite) or :class:`FloquetError`; Ctrl-C stops a run at its next
batch of integrations and raises ``KeyboardInterrupt``. The GIL is released while the
engine runs.
"""

import json
import warnings

import numpy as np

from . import _floquet
from ._floquet import CaseError, FloquetError, NumericalError, TrimError

__all__ = [
    "Case",
    "CaseError",
    "FloquetError",
    "NumericalError",
    "Result",
    "SweepResult",
    "TrimError",
    "analyze",
    "cases",
    "load_case",
    "sweep",
]


def cases():
    """Every built-in case (each shipped ``cases/*.toml``), as ``floquet cases --json``
    lists them: a list of dicts with name, kind, blades, states, controls, order,
    blade_model, aerodynamics and summary."""
    return json.loads(_floquet.cases_json())


def _dotted(key):
    # Python keywords cannot hold dots: flight__advance_ratio is flight.advance_ratio.
    return key.replace("__", ".")


class Case:
    """A case: its TOML text and the label messages name it by (the path or name it was
    loaded from). Make one with :func:`load_case`."""

    def __init__(self, label, text):
        self.label = label
        self.text = text

    def with_keys(self, **overrides):
        """A copy with dotted keys set (``flight__advance_ratio=0.2`` or
        ``**{"flight.advance_ratio": 0.2}``); numbers only, as ``sweep --set`` takes."""
        label, text = _floquet.load_case(
            self.text, [(_dotted(k), v) for k, v in overrides.items()]
        )
        return Case(self.label, text)

    def __repr__(self):
        return f"Case({self.label!r})"


def load_case(path_or_toml_text, **overrides):
    """A case from a file path, a built-in name or TOML text, with dotted keys set:
    ``load_case("cases/tandem.toml", **{"rotors[2].blade.lag_damping": 0.0})`` or
    ``load_case("hover-flap", flight__advance_ratio=0.1)``. Raises :class:`CaseError`
    naming the key when the case is not valid."""
    if isinstance(path_or_toml_text, Case):
        return path_or_toml_text.with_keys(**overrides) if overrides else path_or_toml_text
    label, text = _floquet.load_case(
        str(path_or_toml_text), [(_dotted(k), v) for k, v in overrides.items()]
    )
    return Case(label, text)


def _case(case):
    return case if isinstance(case, Case) else load_case(case)


def _options(theory, workers, integrator, steps_per_rev, rtol, atol, jacobian,
             derivatives, linearization, allow_large, solver=None, modes=None):
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 0:
        raise CaseError(f"workers: expected a whole number >= 0, found {workers!r}")
    return {
        "theory": theory,
        "workers": workers,
        "integrator": integrator,
        "steps_per_rev": steps_per_rev,
        "rtol": rtol,
        "atol": atol,
        "jacobian": jacobian,
        "derivatives": derivatives,
        "linearization": linearization,
        "allow_large": allow_large,
        "solver": solver,
        "modes": None if modes is None else str(modes),
    }


class Result:
    """One analysis: the report (``report``, the JSON document as a dict) and, for a
    converged trim, its matrices as numpy arrays.

    Attributes: ``controls`` (name -> value, rad for a rotor), ``trim_converged``,
    ``iterations``, ``outputs`` (the trim outputs, e.g. thrust_coefficient),
    ``verdict`` ("stable", "neutral", "unstable", or "undetermined" when Krylov pairs did
    not converge; None without a stability analysis), ``state_names``, ``modes`` (one dict per eigenvalue, least damped first, with the
    JSON's fields: damping, frame_frequency, label, shape, multiblade, ...),
    ``eigenvalues`` (z-bar of the EFTM, or z of the FTM), ``multipliers`` (z over the
    common period), ``exponents`` (damping + i frequency per rev of each mode, in the
    theory's frame), ``monodromy`` (Phi over the shooting interval), ``eftm`` (fast
    theory; None for classical), ``right_vectors`` and ``left_vectors`` (column k is mode
    k's; F x = z x, F^T y = z y, y^T x = 1), and with ``linearization=N``: ``azimuths``
    and ``a_matrices`` (N x n x n)."""

    def __init__(self, text, arrays):
        self._text = text
        self.report = json.loads(text)
        trim = self.report["trim"]
        self.trim_converged = trim["converged"]
        self.iterations = trim["iterations"]
        self.controls = dict(zip(trim["control_names"], trim["controls"]))
        self.outputs = dict(trim["outputs"])
        self.state_names = list(trim["state_names"])
        self.initial_state = np.array(trim["initial_state"])
        st = self.report.get("stability")
        self.modes = st["modes"] if st else []
        self.verdict = st["verdict"] if st else None
        a = arrays or {}
        self.monodromy = a.get("monodromy")
        self.eftm = a.get("eftm")
        self.eigenvalues = a.get("eigenvalues")
        self.multipliers = a.get("multipliers")
        self.right_vectors = a.get("right_vectors")
        self.left_vectors = a.get("left_vectors")
        self.azimuths = a.get("azimuths")
        self.a_matrices = a.get("a_matrices")
        # True: A(psi) from the variational right-hand side; False: by differences.
        self.a_matrices_exact = a.get("a_matrices_exact")
        self.exponents = (
            np.array([complex(m["damping"], m["frequency"]) for m in self.modes])
            if st
            else None
        )

    def to_json(self):
        """The report exactly as ``floquet analyze --json`` writes it."""
        return self._text

    def __repr__(self):
        return (
            f"<floquet.Result {self.report['case']}: "
            f"{'converged' if self.trim_converged else 'not converged'} after "
            f"{self.iterations} iterations, {len(self.modes)} modes, {self.verdict}>"
        )


def analyze(case, theory=None, workers=0, integrator=None, steps_per_rev=None,
            rtol=None, atol=None, jacobian=None, derivatives=None, linearization=None,
            allow_large=False, solver=None, modes=None):
    """Trim and stability of a case (a :class:`Case`, a path, a built-in name or TOML
    text), as ``floquet analyze`` runs it.

    ``theory``: "fast" or "classical" (default: the case's); ``workers``: 0 integrates in
    the calling thread, N on N threads (the same results bit for bit); ``integrator``
    ("rk4", "dp45", "dop853"), ``steps_per_rev``, ``rtol``, ``atol``, ``jacobian``
    ("full", "broyden") and ``derivatives`` ("exact", "finite-difference") override the
    case's; ``solver`` ("auto", "dense", "krylov") how the Newton steps are solved and
    ``modes`` ("auto", "all", or a count K: the K least damped by Krylov-Schur) how many
    modes are computed (docs/large-models.md); ``linearization=N`` adds A(psi) at N
    azimuths on the orbit. Returns a
    :class:`Result`; raises :class:`TrimError` (with ``.result`` and ``.diagnosis``) when
    Newton does not converge."""
    c = _case(case)
    opts = _options(theory, workers, integrator, steps_per_rev, rtol, atol, jacobian,
                    derivatives, linearization, allow_large, solver, modes)
    text, arrays, failure = _floquet.analyze(c.text, c.label, opts)
    result = Result(text, arrays)
    if failure is not None:
        code, message = failure
        err = TrimError(message) if code == _floquet.EXIT_NOT_CONVERGED else FloquetError(message)
        err.result = result
        err.diagnosis = result.report["trim"].get("diagnosis")
        raise err
    return result


class SweepResult:
    """A sweep: ``values`` (the swept key's values), per track (a mode followed from point
    to point) ``labels``, and arrays of shape (points, tracks): ``damping``,
    ``frequency_rotating``, ``frequency_nonrotating`` and ``damping_tolerance`` (NaN where a
    point has no mode on that track); ``tracks`` (crossings, unstable ranges), ``points``
    (per point: controls, outputs, modes, error) and ``failed`` (the values without
    modes). ``to_json()`` is what ``floquet sweep --json`` writes."""

    def __init__(self, text):
        self._text = text
        self.report = json.loads(text)
        self.key = self.report["parameter"]["key"]
        self.values = np.array(self.report["parameter"]["values"], dtype=float)
        self.points = self.report["points"]
        self.tracks = self.report["tracks"]
        self.labels = [t["label"] for t in self.tracks]
        shape = (len(self.points), len(self.tracks))
        self.damping = np.full(shape, np.nan)
        self.damping_tolerance = np.full(shape, np.nan)
        self.frequency_rotating = np.full(shape, np.nan)
        self.frequency_nonrotating = np.full(shape, np.nan)
        for i, p in enumerate(self.points):
            for m in p["modes"]:
                j = m["track"]
                self.damping[i, j] = m["damping"]
                self.damping_tolerance[i, j] = m["damping_tolerance"]
                self.frequency_rotating[i, j] = m["frame_frequency"]["rotating"]
                self.frequency_nonrotating[i, j] = m["frame_frequency"]["nonrotating"]
        self.failed = [p["value"] for p in self.points if p["error"] is not None]

    def to_json(self):
        """The document ``floquet sweep --json`` writes."""
        return self._text

    def __repr__(self):
        return (
            f"<floquet.SweepResult {self.key}: {len(self.points)} points, "
            f"{len(self.tracks)} tracks>"
        )


def sweep(case, key, values, theory=None, workers=0, integrator=None, steps_per_rev=None,
          rtol=None, atol=None, allow_large=False):
    """Trim and stability over ``values`` of one dotted ``key`` (``floquet sweep
    --set``), modes tracked from point to point. Returns a :class:`SweepResult`; points
    without modes are listed in ``.failed`` (with a warning), a stop (Ctrl-C, a failure of
    a point's run) raises with the points finished in ``.result``."""
    c = _case(case)
    opts = _options(theory, workers, integrator, steps_per_rev, rtol, atol, None, None,
                    None, allow_large)
    values = [v.item() if isinstance(v, np.generic) else v for v in values]
    try:
        text, failure = _floquet.sweep(c.text, c.label, _dotted(key), values, opts)
    except KeyboardInterrupt as e:
        partial = getattr(e, "partial_json", None)
        if partial is not None:
            e.result = SweepResult(partial)
        raise
    result = SweepResult(text)
    if failure is not None:
        code, message = failure
        if code == _floquet.EXIT_NOT_CONVERGED and len(result.points) == len(values):
            warnings.warn(message, RuntimeWarning, stacklevel=2)
            return result
        err = (NumericalError if code == _floquet.EXIT_NUMERICAL else FloquetError)(message)
        err.result = result
        raise err
    return result
