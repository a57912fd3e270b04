"""The convex twin as a cvxpy problem (DPP), and two ways to solve it: cvxpy's own, and Clarabel fed
directly from cvxpy's compiled parameter map.

The problem is built once per (building, K, program kind) with every changing
number a ``cp.Parameter`` (disciplined parametrised programming), so a solve
only refills parameters; :class:`ClarabelDirect` goes one step further and
updates Clarabel's matrices in place from the entries that changed, which
reads cvxpy's internals (``PARAM_PROB``, the Clarabel interface's cones): the
cvxpy version is pinned in ``pyproject.toml`` and tests compare both paths.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Any

import clarabel
import cvxpy as cp
import numpy as np
import scipy.sparse as sp
from cvxpy.lin_ops.lin_op import CONSTANT_ID
from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones
from cvxpy.settings import PARAM_PROB

from lbcx.building import physics as phy
from lbcx.building.backends import Ops, get_ops
from lbcx.building.physics import N_ACTIONS, N_ZONES, Building
from lbcx.solvers.horizon import Plan, Window


@dataclass(frozen=True)
class ConvexProblem:
    """The parametric K-step convex problem and its parameters (by name)."""

    problem: cp.Problem
    params: dict[str, cp.Parameter]
    U: cp.Variable  # [K, 6]
    X: cp.Variable  # [K + 1, 5]
    K: int
    #: Per solver and options, what solving needs beyond the problem (:class:`ClarabelDirect`).
    cache: dict[Any, Any] = field(default_factory=dict, compare=False, repr=False)

    def values(self, win: Window, building: Building, theta: np.ndarray | None = None,
               q: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """One window's numbers for the parameters, by name."""
        F, G, c, g, h = phy.linear_coefficients(building, win.u_prev, win.T0, win.w)
        lbu, ubu = win.action_bounds(building)
        values = {"x0": win.x0, "F": sparse_values(F, building, "F"), "G": sparse_values(G, building, "G"),
                  "c": c, "g": g, "h": h,
                  # The planner's price must be >= 0 for the problem to stay convex (DAP and TOU are).
                  "price": np.maximum(win.price, 0.0), "lo": win.lo, "hi": win.hi, "lbu": lbu, "ubu": ubu}
        if win.limit is not None:
            values["limit"] = win.limit
        if "theta" in self.params:
            values["theta"] = np.zeros(N_ZONES) if theta is None else theta
        if "q" in self.params:
            values["q"] = np.zeros(N_ZONES) if q is None else q
        return {k: np.asarray(v, dtype=float) for k, v in values.items()}

    def set(self, values: dict[str, np.ndarray]) -> None:
        """Write :meth:`values` into the cvxpy parameters (cvxpy's own solve path; compiling)."""
        for k, v in values.items():
            self.params[k].value = v


def sparse_values(M: Any, building: Building, name: str) -> Any:
    """The entries of ``F [..., 5, 5]`` or ``G [..., 5, 6]`` on :func:`~lbcx.building.physics.linear_pattern`,
    the values of the problem's parameter ``name`` (numpy or torch, leading batch axes allowed)."""
    rows, cols = phy.linear_pattern(building)[0 if name == "F" else 1]
    if isinstance(M, np.ndarray):
        off = M.copy()
        off[..., rows, cols] = 0.0
        # The pattern is the physics' own: an entry off it is a modelling error, not a user error.  (NaN
        # inputs go on to the solver, which fails and is counted like any failed solve.)
        if np.any(np.isfinite(off) & (off != 0.0)):
            raise RuntimeError(f"MPC-C: {name} has nonzeros outside physics.linear_pattern")
    return M[..., rows, cols]


def sparse_product(V: cp.Expression, vals: cp.Parameter, pattern: tuple[np.ndarray, np.ndarray],
                   n_out: int) -> cp.Expression:
    """``V @ M.T`` for the ``M`` with the entries ``vals`` at ``pattern = (rows, cols)`` and zeros elsewhere.

    Written on the nonzeros only, so the compiled problem holds no structural zeros (dense
    5x5 and 5x6 parameters would put entries that are always 0 into the constraints, and
    Clarabel's factorisations would pay for them).
    """
    rows, cols = pattern
    gather = np.zeros((rows.size, n_out))
    gather[np.arange(rows.size), rows] = 1.0
    return cp.multiply(V[:, cols], cp.reshape(vals, (1, rows.size), order="F")) @ gather


def projection_ops() -> tuple[Ops, list[cp.Constraint]]:
    """cvxpy ops whose squared distances use one violation variable, and the list of its constraints.

    ``dist(v, [lo, hi])^2 = min_{lo <= v - z <= hi} z^2``: the violation ``z`` is
    ``v`` minus its projection on the interval (OPT's exact reformulation,
    :func:`lbcx.solvers.nlp.projection_ops`, written with ``z = v - y``).  cvxpy
    writes ``max(., 0)^2`` with two epigraph variables, four inequalities and an
    equality per entry; this form needs one variable and two inequalities, so the
    conic problem is smaller and Clarabel needs fewer iterations, at the same
    costs.  Only for affine ``v``: the zone temperatures, and the power
    of the PC penalty, affine in the epigraph variables of the chiller and the fan
    (:func:`build_convex_problem`).  The square of a convex ``v`` is not DCP; such a
    ``v`` keeps ``max(v - hi, 0)^2``.
    """
    cons: list[cp.Constraint] = []
    plain = get_ops("cvxpy")

    def sqdist(v: cp.Expression, lo: Any, hi: Any) -> cp.Expression:
        if not v.is_affine():
            return phy.outside_sq(v, lo, hi, plain)
        z = cp.Variable(v.shape)  # z = v - y, the violation: y = v - z in [lo, hi]
        cons.extend(([] if lo is None else [v - z >= lo]) + ([] if hi is None else [v - z <= hi]))
        return cp.square(z)

    return replace(plain, sqdist=sqdist), cons


def _parameters(K: int, n_F: int, n_G: int, has_limit: bool, terminal: str | None) -> dict[str, cp.Parameter]:
    """Every number of the problem that changes between solves."""
    P = {
        "x0": cp.Parameter(N_ZONES, name="x0"),
        # The nonzeros of the dynamics' F [5, 5] and G [5, 6] (physics.linear_pattern; sparse_values).
        "F": cp.Parameter(n_F, name="F"),
        "G": cp.Parameter(n_G, name="G"),
        "c": cp.Parameter((K, N_ZONES), name="c"),
        "g": cp.Parameter((K, N_ACTIONS), name="g"),
        "h": cp.Parameter(K, name="h"),
        "price": cp.Parameter(K, nonneg=True, name="price"),
        "lo": cp.Parameter(K, name="lo"),
        "hi": cp.Parameter(K, name="hi"),
        "lbu": cp.Parameter((K, N_ACTIONS), name="lbu"),
        "ubu": cp.Parameter((K, N_ACTIONS), name="ubu"),
    }
    if has_limit:
        P["limit"] = cp.Parameter(K, name="limit")
    if terminal:
        P["theta"] = cp.Parameter(N_ZONES, name="theta")
    if terminal == "quadratic":
        P["q"] = cp.Parameter(N_ZONES, nonneg=True, name="q")
    return P


@lru_cache(maxsize=32)
def build_convex_problem(building: Building, K: int, has_limit: bool, weights: phy.Weights,
                         terminal: str | None = None) -> ConvexProblem:
    """Build (once, cached) the DPP problem over ``K`` stages.

    ``terminal`` adds MPC-CL's learned value of the state left at the end of
    the horizon: ``linear`` ``theta . x_K``, or ``quadratic``
    ``theta . x_K + sum(q * x_K^2)`` with ``q >= 0`` (convex).
    """
    if terminal not in (None, "linear", "quadratic"):
        raise ValueError(f"controller.form={terminal!r}: expected linear or quadratic")
    ops, aux_bounds = projection_ops()
    pat_F, pat_G = phy.linear_pattern(building)
    P = _parameters(K, pat_F[0].size, pat_G[0].size, has_limit, terminal)
    U = cp.Variable((K, N_ACTIONS), name="U")
    X = cp.Variable((K + 1, N_ZONES), name="X")
    # Epigraph of the chiller's max(load, 0): the price multiplies the power, and DPP forbids a
    # parameter times an expression holding parameters (the load's coefficients).  At the optimum
    # S = max(load, 0) wherever power costs something.
    S = cp.Variable(K, nonneg=True, name="S")
    load = cp.sum(cp.multiply(P["g"], U), axis=1) + P["h"]
    # Epigraph of the fan's k1 sum(m)^3 + k2 (fan = the fan's power at the optimum, for the same
    # reason), so that the power is affine in (S, fan): otherwise cvxpy builds the cube's two cones
    # once per term holding the power (PC: the energy and the penalty), and the penalty takes the
    # large max(., 0)^2 form.  A smaller PC problem, fewer iterations per solve, same costs.
    fan = cp.Variable(K, name="fan")
    dynamics = sparse_product(X[:-1], P["F"], pat_F, N_ZONES) + sparse_product(U, P["G"], pat_G, N_ZONES) + P["c"]
    cons = [X[0] == P["x0"], X[1:] == dynamics, P["lbu"] <= U, P["ubu"] >= U, load <= S]
    stage = []
    for k in range(K):
        cons.append(fan[k] >= phy.fan_power(building, phy.total_flow(U[k], ops)))
        p_total = phy.power_linearized(building, U[k], None, None, ops, load=S[k], fan=fan[k])[2]
        st = phy.Stage(P["price"][k], P["lo"][k], P["hi"][k], weights, P["limit"][k] if has_limit else None)
        stage.append(phy.cost_terms(building, X[k], U[k], None, st, ops, p_total=p_total)["cost"])
    objective = cp.sum(cp.hstack(stage))
    if terminal:
        objective = objective + P["theta"] @ X[K]
    if terminal == "quadratic":
        objective = objective + cp.sum(cp.multiply(P["q"], cp.square(X[K])))
    problem = cp.Problem(cp.Minimize(objective), cons + aux_bounds)
    if not problem.is_dcp(dpp=True):  # a modelling error, not a user error
        raise RuntimeError("MPC-C problem is not DPP")
    return ConvexProblem(problem, P, U, X, K)


#: Clarabel settings under the user's ``solver_options``.  Iterative refinement of each KKT solve
#: (on by Clarabel's default) off: here it costs much of Clarabel's time and changes neither
#: the iterations nor the optimum.  Presolve off: less time, same iterations and costs.  Presolve
#: off and structural zeros kept are also what in-place data updates need.  Tolerances (gap and
#: feasibility) 1e-7, looser than Clarabel's 1e-8: the closed loop is no more exact at 1e-8 (a
#: day's cost moves only where its plan flips between near-equal optima, and then either way with
#: the tolerance), and each solve takes fewer iterations (docs/decisions.md).
CLARABEL_DEFAULTS: dict[str, Any] = {"iterative_refinement_enable": False, "presolve_enable": False,
                                     "input_sparse_dropzeros": False,
                                     "tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7}


@dataclass(eq=False)  # hashed by identity: the key of its solvers in a memory
class ClarabelDirect:
    """The compiled problem's parameter-to-data map, applied by hand to Clarabel solvers' data.

    cvxpy compiles a DPP problem once into a linear map from the parameter
    vector to the solver's data (its ``ParamConeProg``).  Applying it through
    ``get_problem_data`` validates every parameter value and builds a dozen
    scipy matrices per call, which costs about as much as Clarabel's solve
    here.  This keeps the map's matrices
    and the data's fixed sparsity, and per solve only multiplies the
    parameter vector and overwrites Clarabel's data in place (``update``):
    the numbers cvxpy would pass (the tests check the optimum against
    ``Problem.solve``).  A Clarabel solver keeps the equilibration it computed
    from the first data it was given, so its plans depend slightly on that
    first problem: the solvers live in a ``memory`` the caller owns (MPC-C:
    one per day, as MPC's FATROP solvers).
    """

    cols: dict[int, tuple[int, int]]  # parameter id -> (first column, size) in the parameter vector
    n_params: int
    offsets: dict[int, int]  # variable id -> offset in the primal vector
    q_map: Any  # CSR (n + 1) x (n_params + 1): q, then the objective's constant
    a_map: Any  # CSR: the values of [A | b], column by column (cvxpy's CSC order)
    a_pattern: tuple[np.ndarray, np.ndarray, tuple[int, int]]  # A's row indices, column pointers, shape
    b_rows: np.ndarray  # the rows of b's stored values
    p_map: Any | None  # CSR: the values of P (both triangles); None when P has no entries
    p_upper: np.ndarray | None  # which of them are on or above the diagonal (Clarabel takes triu(P))
    p_pattern: tuple[np.ndarray, np.ndarray] | None  # triu(P)'s row indices and column pointers
    cones: list[Any]
    settings: Any

    @classmethod
    def build(cls, cvx: ConvexProblem, values: dict[str, np.ndarray], options: dict[str, Any]) -> ClarabelDirect:
        """Compile (cvxpy) with ``values`` in the parameters and keep the map."""
        cvx.set(values)
        data, chain, inverse = cvx.problem.get_problem_data("CLARABEL", enforce_dpp=True)
        prog = data[PARAM_PROB]
        if set(prog.param_id_to_col) - {CONSTANT_ID} != {p.id for p in cvx.params.values()}:
            raise RuntimeError("MPC-C: cvxpy's compiled parameters are not the problem's own")
        prog.reduced_A.cache(keep_zeros=False)
        indices, indptr, (m, n1) = prog.reduced_A.problem_data_index
        n = n1 - 1
        nnz = int(indptr[n])
        if not sp.csc_array((np.ones(nnz), indices[:nnz], indptr[: n + 1]), shape=(m, n)).has_sorted_indices:
            raise RuntimeError("MPC-C: cvxpy's constraint data is not in sorted CSC order")  # Clarabel's order
        p_map = p_upper = p_pattern = None
        if prog.reduced_P is not None and prog.reduced_P.matrix_data is not None:
            prog.reduced_P.cache(keep_zeros=False)
            if prog.reduced_P.problem_data_index is not None:
                p_idx, p_ptr, _ = prog.reduced_P.problem_data_index
                col = np.repeat(np.arange(n), np.diff(p_ptr))
                p_upper = p_idx <= col
                p_map = sp.csr_array(prog.reduced_P.reduced_mat)
                p_pattern = (p_idx[p_upper], np.r_[0, np.cumsum(np.bincount(col[p_upper], minlength=n))])
        return cls(cols={pid: (c, prog.param_id_to_size.get(pid, 1)) for pid, c in prog.param_id_to_col.items()},
                   n_params=int(prog.total_param_size),
                   offsets=[i.var_offsets for i in inverse if hasattr(i, "var_offsets")][-1],
                   q_map=sp.csr_array(prog.q), a_map=sp.csr_array(prog.reduced_A.reduced_mat),
                   a_pattern=(indices[:nnz], indptr[: n + 1], (m, n)), b_rows=np.asarray(indices[nnz:]),
                   p_map=p_map, p_upper=p_upper, p_pattern=p_pattern, cones=dims_to_solver_cones(data["dims"]),
                   settings=chain.solver.parse_solver_opts(False, {**CLARABEL_DEFAULTS, **options}))

    def solve(self, cvx: ConvexProblem, values: dict[str, np.ndarray], memory: dict[Any, Any]) -> tuple[Any, float]:
        """Clarabel's result for these parameter values, and the problem's objective value.

        ``memory[self]`` holds the solver, built from this solve's data on first use and updated in place after,
        and the data it was last given.
        """
        if values.keys() != cvx.params.keys():
            raise ValueError(f"MPC-C: parameter values for {sorted(values)}, expected {sorted(cvx.params)}")
        vec = np.zeros(self.n_params + 1)
        for name, v in values.items():
            param = cvx.params[name]
            if v.shape != param.shape:  # what cvxpy's Parameter.value would have checked
                raise ValueError(f"MPC-C: parameter {name} has shape {v.shape}, expected {param.shape}")
            c, size = self.cols[param.id]
            vec[c: c + size] = v.ravel(order="F")
        vec[self.cols[CONSTANT_ID][0]] = 1.0
        a_idx, a_ptr, (m, n) = self.a_pattern
        ab, qd = self.a_map @ vec, self.q_map @ vec
        a_vals, q, b = -ab[: a_idx.size], qd[:n], np.zeros(m)  # cvxpy's A x + s = b reads -A for Clarabel
        b[self.b_rows] = ab[a_idx.size:]
        p_vals = None if self.p_map is None else (self.p_map @ vec)[self.p_upper]
        data = {"q": q, "A": a_vals, "b": b, **({} if p_vals is None else {"P": p_vals})}
        solver, sent = memory.get(self, (None, {}))
        if solver is None or not solver.is_data_update_allowed():  # e.g. presolve turned on in solver_options
            P = (sp.csc_array((n, n)) if p_vals is None
                 else sp.csc_array((p_vals, *self.p_pattern), shape=(n, n)))
            A = sp.csc_array((a_vals, a_idx, a_ptr), shape=(m, n))
            solver = clarabel.DefaultSolver(P, q, A, b, self.cones, self.settings)
        else:
            # Only the entries that changed since the last solve, as Python lists: Clarabel's binding
            # reads a numpy array element by element (slow for a whole problem's data), and a step
            # changes about a third of the entries (the linearisation's).
            changed = {}
            for key, new in data.items():
                idx = np.flatnonzero(new != sent[key])
                if idx.size:
                    changed[key] = (idx.tolist(), new[idx].tolist())
            if changed:  # update() with no data panics in Clarabel's binding
                solver.update(**changed)
        memory[self] = (solver, data)
        raw = solver.solve()
        return raw, float(raw.obj_val) + float(qd[n])


def solve_convex(cvx: ConvexProblem, values: dict[str, np.ndarray], solver: str, options: dict[str, Any],
                 warm: bool, memory: dict[Any, Any]) -> tuple[Plan | None, dict[str, Any]]:
    """Solve for the parameter ``values`` (:meth:`ConvexProblem.values`); ``(None, info)`` unless optimal.

    Clarabel is called through :class:`ClarabelDirect` (one per problem and
    options; its solvers in the caller's ``memory``), reading the actions and
    states from the primal vector; an interior-point method, it takes no warm
    start (``warm`` is for the other solvers).  ``Problem.solve`` would also recover
    the duals of every constraint and re-evaluate the objective tree, which
    costs more than the solve itself for this small problem (a profile: 13 of
    20 ms at K=12).  Other solvers take the standard path.
    """
    if solver.upper() != "CLARABEL":
        cvx.set(values)
        return _solve_standard(cvx, solver, options, warm)
    key = ("clarabel", tuple(sorted(options.items())))
    if key not in cvx.cache:
        cvx.cache[key] = ClarabelDirect.build(cvx, values, options)
    direct: ClarabelDirect = cvx.cache[key]
    tic = time.perf_counter()
    raw, objective = direct.solve(cvx, values, memory)
    status = str(raw.status)
    # Wall time of the data update and the solve (Clarabel's own solve_time read above the caller's
    # wall clock here, so it is not used).
    info = {"success": status in ("Solved", "AlmostSolved"), "status": status, "iterations": int(raw.iterations),
            "objective": objective, "solver_s": time.perf_counter() - tic}
    if not info["success"]:
        return None, info
    z = np.asarray(raw.x)
    o = direct.offsets
    U = z[o[cvx.U.id]: o[cvx.U.id] + cvx.U.size].reshape(cvx.U.shape, order="F")
    X = z[o[cvx.X.id]: o[cvx.X.id] + cvx.X.size].reshape(cvx.X.shape, order="F")
    return Plan(U, X[1:]), info


def _solve_standard(cvx: ConvexProblem, solver: str, options: dict[str, Any],
                    warm: bool) -> tuple[Plan | None, dict[str, Any]]:
    try:
        cvx.problem.solve(solver=solver, warm_start=warm, **options)
    except cp.error.SolverError as err:
        return None, {"success": False, "status": f"solver error: {err}"[:200], "iterations": -1}
    st = cvx.problem.solver_stats
    ok = cvx.problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    info = {"success": ok, "status": cvx.problem.status,
            "iterations": int(st.num_iters) if st and st.num_iters is not None else -1,
            "solver_s": float(st.solve_time) if st and st.solve_time is not None else float("nan")}
    if not ok:
        return None, info
    return Plan(np.asarray(cvx.U.value), np.asarray(cvx.X.value[1:])), info
