"""Batched gait evaluations on one machine or a Ray cluster (``--backend``, ``--workers``).

Every backend runs the same :meth:`GaitSim.evaluate
<lizard_mj.biomech.sim.GaitSim.evaluate>` on a simulator of its own, built from one
:class:`EvalSpec`, so results do not depend on the backend, the number of workers or the
order of the points (the tests hold serial, threads, processes and Ray to each other bit for
bit):

* ``serial``: one simulator in this thread;
* ``threads``: a thread pool, one simulator per thread (``mujoco.rollout`` and MuJoCo's
  stepping release the GIL; planning and touch-downs hold it);
* ``processes``: a pool of spawned processes, one simulator each (no GIL at all; a process
  costs a second or so to start);
* ``ray``: Ray actors, one simulator each, on a local Ray instance or a cluster
  (``address``); the package must be importable on every node.

A gait that cannot be run (a joint past its range, a diverging simulation, a joint that cannot
follow) is a result with ``ok = False`` and its ``error``, never an exception, so a sweep or
an optimiser can go on.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass

from lizard_mj import defaults, paper
from lizard_mj.biomech.gait import (
    FREE_PERIOD_NAMES,
    PARAM_NAMES,
    STANCE_MODELS,
    YAW_HOLDS,
    GaitConfig,
    GaitParams,
)
from lizard_mj.biomech.model import GRM_PLACES, INTEGRATORS, morphology
from lizard_mj.biomech.warm import Chain
from lizard_mj.errors import LizardInputError

BACKENDS = defaults.BACKENDS
#: Result keys of one evaluation, all floats (NaN where the gait could not be run).
RESULT_KEYS = (
    "cost_eq21",
    "cost_waist",
    "cost_tail",
    "cost_legs",
    "speed_m_s",
    "stride_length_mm",
    "stride_duration_ms",
    "stride_frequency_hz",
    "duty_factor",
    "flight_share",
    "hip_height_mm",
)


@dataclass(frozen=True)
class EvalSpec:
    """Everything a worker needs to build its simulator (picklable, hashable).

    Attributes:
        morphology: Morphology name (``paper`` or ``authors-code``).
        timestep: Simulation step (s); None keeps the model's 1e-5 s.
        grm_at: Where the ground-reaction yaw moment acts: ``root`` or ``pelvis``.
        yaw_hold: ``always`` or ``stance`` (:class:`~lizard_mj.biomech.gait.GaitConfig`).
        stance: ``weld`` or ``connect`` (:class:`~lizard_mj.biomech.gait.GaitConfig`).
        integrator: One of :data:`~lizard_mj.biomech.model.INTEGRATORS`.
        period: Stride period T (s).
        speed: Start speed (m/s).
    """

    morphology: str = "paper"
    timestep: float | None = None
    grm_at: str = GRM_PLACES[0]
    yaw_hold: str = YAW_HOLDS[0]
    stance: str = STANCE_MODELS[0]
    integrator: str = INTEGRATORS[0]
    period: float = paper.GAIT_PERIOD
    speed: float = paper.RUN_SPEED

    def morph(self):
        """The :class:`~lizard_mj.biomech.model.Morphology` named by this spec."""
        return morphology(self.morphology)

    def config(self) -> GaitConfig:
        """The gait settings of this spec."""
        return GaitConfig(
            period=self.period, speed=self.speed, yaw_hold=self.yaw_hold, stance=self.stance
        )

    def build(self):
        """A fresh :class:`~lizard_mj.biomech.sim.GaitSim` for this spec."""
        from lizard_mj.biomech.sim import GaitSim
        from lizard_mj.mjutil import quiet_mujoco

        quiet_mujoco()  # workers: failed gaits are results, not prints
        return GaitSim(
            self.morph(),
            self.config(),
            integrator=self.integrator,
            timestep=self.timestep,
            grm_at=self.grm_at,
            nthread=1,
        )

    def as_dict(self) -> dict:
        """Field name -> value."""
        return asdict(self)

    def evaluation(self) -> dict:
        """How a point is evaluated, as a sweep records it (:func:`.window.rule`)."""
        from lizard_mj.biomech import window

        return window.rule()


def evaluate_point(sim, x: Sequence[float], chain=None) -> dict:
    """Evaluate the Table 4 vector ``x`` (rad; a tenth value is ``period_s``, s) on ``sim``.

    With ``chain`` (:class:`~lizard_mj.biomech.warm.Chain`), the run starts warm where the
    chain can predict its state. A failed gait gives ``ok=False`` (and restarts the chain).
    The keys are :data:`RESULT_KEYS`, or the simulator's own ``result_keys`` where it has
    them (the free trunk's, :class:`~lizard_mj.biomech.free_search.FreePoint`).
    """
    keys = getattr(sim, "result_keys", RESULT_KEYS)
    try:
        out = sim.evaluate(GaitParams.from_vector(x), chain)
        out = {k: float(out[k]) for k in keys}
        out.update(ok=True, error="")
    except LizardInputError as e:
        out = dict.fromkeys(keys, math.nan)
        out.update(ok=False, error=str(e))
        if chain is not None:
            chain.reset()
    return out


def _evaluations(sim, xs: Sequence[Sequence[float]], chained: bool) -> Iterator[dict]:
    """Evaluate ``xs`` in order, as one chain of neighbouring gaits if ``chained``."""
    chain = Chain() if chained else None
    for x in xs:
        yield evaluate_point(sim, x, chain)


def evaluate_chain(sim, xs: Sequence[Sequence[float]]) -> list[dict]:
    """Evaluate ``xs`` in order as one chain of neighbouring gaits (:mod:`.warm`)."""
    return list(_evaluations(sim, xs, True))


# Worker-side state: one simulator per thread or process, per spec.
_LOCAL = threading.local()


def _sim_for(spec: EvalSpec):
    cache = getattr(_LOCAL, "sims", None)
    if cache is None:
        cache = _LOCAL.sims = {}
    if spec not in cache:
        cache[spec] = spec.build()
    return cache[spec]


def worker_init(parent: int) -> None:
    """A process worker dies with the process that started it and leaves Ctrl-C to it.

    Linux delivers SIGKILL to the worker when its parent ends, however it ends (SIGTERM,
    SIGKILL, a crash); elsewhere the worker at least notices an orphaned start.
    """
    import ctypes
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the search between batches
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the parent was gone before the line above took effect
        os._exit(1)


def _eval_chunk(spec: EvalSpec, xs: list[list[float]], chained: bool = False) -> list[dict]:
    return list(_evaluations(_sim_for(spec), xs, chained))


#: Seconds to wait for a Ray head's port to answer before giving up.
RAY_CONNECT_TIMEOUT_S = 10.0


def check_ray_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Raise one clear error unless ``address`` (``host:port`` or ``ray://host:port``) answers.

    Ray itself retries an unreachable head for a minute or more, and its client form needs
    ``ray[client]`` (the ``ray`` extra installs it); this checks both first.

    Raises:
        LizardInputError: a malformed address, no ``ray[client]`` for ``ray://``, or nothing
            listening there within ``timeout_s``.
    """
    import socket

    rest = address.removeprefix("ray://")
    if address.startswith("ray://"):
        try:
            import grpc  # noqa: F401  (what ray[client] adds)
        except ImportError:
            raise LizardInputError(
                f"`address` {address} is Ray's client form, which needs ray[client]: "
                "pip install 'lizard-mj[ray]' (or pip install 'ray[client]')"
            ) from None
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise LizardInputError(f"`address` must be host:port or ray://host:port, got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise LizardInputError(
            f"no Ray head answers at {address} ({reason} within {timeout_s:g} s): start one "
            "with 'ray start --head' there, or check the host and port"
        ) from None


def _chunks(n: int, size: int) -> list[tuple[int, int]]:
    return [(a, min(a + size, n)) for a in range(0, n, size)]


class Evaluator:
    """A pool of gait simulators behind one ``map``; use as a context manager.

    Args:
        spec: What to simulate.
        backend: ``serial``, ``threads``, ``processes`` or ``ray``.
        workers: Parallel workers (default: every core; 1 for ``serial``).
        address: Ray cluster address (``ray`` only; default: start a local instance).

    Raises:
        LizardInputError: an unknown backend, a bad worker count, or Ray not installed.
    """

    def __init__(
        self,
        spec: EvalSpec,
        backend: str = "threads",
        workers: int | None = None,
        address: str | None = None,
    ) -> None:
        if backend not in BACKENDS:
            raise LizardInputError(
                f"unknown backend {backend!r}: choose one of {', '.join(BACKENDS)}"
            )
        if workers is not None and (not isinstance(workers, int) or workers < 1):
            raise LizardInputError(f"workers must be a positive integer, got {workers!r}")
        if address is not None and backend != "ray":
            raise LizardInputError("`address` is for `backend` ray only")
        self.spec = spec
        self.backend = backend
        self.workers = 1 if backend == "serial" else (workers or os.cpu_count() or 1)
        self._pool = None
        self._actors: list = []
        self._ray_started = False
        # One BLAS thread per worker: the plan's small products gain nothing from more, and
        # BLAS threads on top of the workers' oversubscribe the cores (Ray does the same for
        # its workers). Spawned processes inherit the variable; this process gets a limit
        # for the evaluator's lifetime.
        from lizard_mj.mjutil import one_blas_thread

        self._blas = one_blas_thread()
        if backend == "processes":
            os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        if backend == "threads":
            self._pool = ThreadPoolExecutor(self.workers)
        elif backend == "processes":
            import multiprocessing

            ctx = multiprocessing.get_context("spawn")  # MuJoCo and threads: no fork
            self._pool = ProcessPoolExecutor(
                self.workers, mp_context=ctx, initializer=worker_init, initargs=(os.getpid(),)
            )
        elif backend == "ray":
            try:
                self._start_ray(address)
            except BaseException:  # a failed start leaves no BLAS limit behind
                self.close()
                raise

    def _start_ray(self, address: str | None) -> None:
        try:
            import ray
        except ImportError:
            raise LizardInputError(
                "`backend` ray needs Ray: pip install 'lizard-mj[ray]' (or pip install ray)"
            ) from None
        if not ray.is_initialized():
            if address:
                check_ray_address(address)
            kw = {"address": address} if address else {"num_cpus": self.workers}
            try:
                ray.init(include_dashboard=False, log_to_driver=False, **kw)
            except (ConnectionError, RuntimeError, ImportError) as exc:
                text = str(exc).strip()
                first = text.splitlines()[0] if text else type(exc).__name__
                raise LizardInputError(
                    f"cannot join the Ray cluster at {address}: {first}"
                ) from None
            self._ray_started = True
        actor = ray.remote(num_cpus=1)(_RayWorker)
        self._actors = [actor.remote(self.spec) for _ in range(self.workers)]

    def map(self, xs: Iterable[Sequence[float]], chunk: int | None = None) -> list[dict]:
        """Evaluate every vector in ``xs``; results in the same order.

        Each is in rad, Table 4 order, optionally with ``period_s`` (s) last.
        """
        items = list(xs)
        out: list[dict | None] = [None] * len(items)
        for i, r in self.imap(items, chunk=chunk):
            out[i] = r
        return out  # type: ignore[return-value]

    def imap(
        self,
        xs: Sequence[Sequence[float]],
        chunk: int | None = None,
        chains: Sequence[tuple[int, int]] | None = None,
    ) -> Iterator[tuple[int, dict]]:
        """Evaluate ``xs``, yielding ``(index, result)`` as chunks finish (any order).

        ``chains``, ranges ``[a, b)`` of ``xs`` that together cover it, makes each range a
        chunk evaluated in order as one chain of neighbouring gaits
        (:func:`evaluate_chain`): results then depend on the ranges, never on the backend
        or the workers.
        """
        items = [[float(v) for v in x] for x in xs]
        for x in items:
            if len(x) not in (len(PARAM_NAMES), len(FREE_PERIOD_NAMES)):
                raise LizardInputError(
                    f"need {len(PARAM_NAMES)} gait parameters (or {len(FREE_PERIOD_NAMES)} "
                    f"with period_s), got {len(x)}"
                )
        n = len(items)
        if n == 0:
            return
        # at least four chunks a worker: a CMA-ES generation (10 or so) goes one a chunk, so
        # no worker idles while another finishes a second gait of its last chunk
        size = chunk or max(1, min(16, n // (4 * self.workers)))
        chained = chains is not None
        parts = [(int(a), int(b)) for a, b in chains] if chained else _chunks(n, size)
        if self.backend == "serial":
            sim = _sim_for(self.spec)
            for a, b in parts:
                for j, r in enumerate(_evaluations(sim, items[a:b], chained)):
                    yield a + j, r
            return
        if self.backend == "ray":
            yield from self._imap_ray(items, parts, chained)
            return
        futs = {self._pool.submit(_eval_chunk, self.spec, items[a:b], chained): a for a, b in parts}
        try:
            for f in as_completed(futs):
                a = futs[f]
                for j, r in enumerate(f.result()):
                    yield a + j, r
        finally:
            for f in futs:
                f.cancel()

    def _imap_ray(self, items, parts, chained: bool) -> Iterator[tuple[int, dict]]:
        import ray

        pending: dict = {}
        queue = list(parts)
        idle = list(self._actors)
        try:
            while queue or pending:
                while queue and idle:
                    a, b = queue.pop(0)
                    actor = idle.pop()
                    pending[actor.run.remote(items[a:b], chained)] = (a, actor)
                done, _ = ray.wait(list(pending), num_returns=1)
                a, actor = pending.pop(done[0])
                idle.append(actor)
                for j, r in enumerate(ray.get(done[0])):
                    yield a + j, r
        finally:
            for ref in pending:
                ray.cancel(ref)

    def close(self) -> None:
        """Stop the workers (and a Ray instance this evaluator started)."""
        if self._blas is not None:
            self._blas.restore_original_limits()
            self._blas = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        if self._actors:
            import ray

            for a in self._actors:
                ray.kill(a)
            self._actors = []
            if self._ray_started:
                ray.shutdown()
                self._ray_started = False

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _RayWorker:
    """A Ray actor: evaluates chunks on its process's simulator."""

    def __init__(self, spec: EvalSpec) -> None:
        self.spec = spec
        _sim_for(spec)  # build it now, not on the first chunk

    def run(self, xs: list[list[float]], chained: bool = False) -> list[dict]:
        return _eval_chunk(self.spec, xs, chained)
