"""Tests of the coupling loop against fake partners with known coupled answers.

The fakes are condensed linear subdomains (paper eq. 22): the force exerted on the subdomain
at its interface degrees of freedom is ``f = K u + f0``.  A Dirichlet solve returns that
force (the reaction) for the given ``u``; a Neumann solve returns ``u`` solving
``K u = f - f0`` on the Neumann degrees of freedom.  The monolithic answer of a coupled
model is the solution of the summed interface equations ``sum K u + f0 = 0``.

With A supported (Neumann side, stiffness ``K_A``) and B the Dirichlet side (``K_B``), one
coupling iteration is the affine map ``x -> -K_A^-1 (K_B x + f0_B)``; constant relaxation
(eq. 25) contracts the error by ``max |1 - alpha (1 + lambda)|`` over the generalised
eigenvalues ``lambda`` of ``(K_B, K_A)``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bemdem.coupling import (
    DIRICHLET,
    IQNILS,
    Aitken,
    Constant,
    Interface,
    Result,
    State,
    couple,
    solving_sequence,
    solving_sequence_of,
)
from bemdem.errors import ModelError, SolverError

TOL = 1e-4


class LinearPartner:
    """Condensed linear subdomain: force on it ``f = K u + f0`` on all its interface dofs.

    Dofs are ordered interface by interface (in the order of ``nodes``), node by node,
    ``(x, y)``: the row-major flattening of the ``[n, 2]`` arrays.
    """

    def __init__(self, name, nodes, K, f0=None, supported=True):
        self.name = name
        self.nodes = {k: np.asarray(v, float) for k, v in nodes.items()}
        self.K = np.asarray(K, float)
        self.f0 = np.zeros(len(self.K)) if f0 is None else np.asarray(f0, float).ravel()
        self._supported = supported
        self.slices, start = {}, 0
        for key, xy in self.nodes.items():
            self.slices[key] = slice(start, start + xy.size)
            start += xy.size
        assert start == len(self.K) == len(self.f0)
        self.calls = 0
        self.last_conditions = None
        self.last_states = None

    def is_supported(self):
        return self._supported

    def interface_nodes(self, key):
        return self.nodes[key]

    def solve(self, conditions):
        self.calls += 1
        n = len(self.K)
        u, f, dirichlet = np.zeros(n), np.zeros(n), np.zeros(n, bool)
        for key, cond in conditions.items():
            s = self.slices[key]
            if cond.kind == DIRICHLET:
                u[s], dirichlet[s] = cond.values.ravel(), True
            else:
                f[s] = cond.values.ravel()
        nm, dm = ~dirichlet, dirichlet
        if nm.any():
            rhs = f[nm] - self.f0[nm] - self.K[np.ix_(nm, dm)] @ u[dm]
            u[nm] = np.linalg.solve(self.K[np.ix_(nm, nm)], rhs)
        force = self.K @ u + self.f0
        self.last_conditions = {k: (c.kind, c.values.copy()) for k, c in conditions.items()}
        self.last_states = {
            k: State(u[s].reshape(-1, 2), force[s].reshape(-1, 2)) for k, s in self.slices.items()
        }
        return self.last_states

    def last_cost(self):
        return {"steps": 1, "seconds": 0.0}


class Prescribed:
    """Prescribed motion: returns ``u0`` on its interface whatever the force."""

    def __init__(self, name, key, nodes, u0):
        self.name, self.key = name, key
        self.nodes, self.u0 = np.asarray(nodes, float), np.asarray(u0, float)
        self.calls = 0

    def is_supported(self):
        return True

    def interface_nodes(self, key):
        return self.nodes

    def solve(self, conditions):
        self.calls += 1
        return {self.key: State(self.u0.copy(), conditions[self.key].values.copy())}


NODE = np.array([[0.0, 1.0]])
P = np.array([3.0, -5.0])


def free_spring_model(kA=4.0):
    """A: spring ``kA`` fixed at its far end; B: free spring loaded by ``P`` at its far end.

    B transmits ``P`` whatever its interface displacement: ``f_B = -P``, so ``u = P / kA``.
    """
    A = LinearPartner("A", {"i": NODE}, kA * np.eye(2))
    B = LinearPartner("B", {"i": NODE}, np.zeros((2, 2)), f0=-P, supported=False)
    return {"A": A, "B": B}, [Interface("i", "A", "B")]


def grounded_spring_model(kA=2.0, kB=6.0, kG=30.0):
    """B: spring ``kB`` from the interface to a node held by a ground spring ``kG`` and loaded
    by ``P``.  Condensed: ``K_B = kB kG / (kB + kG)``, ``f0_B = -kB / (kB + kG) P``; both
    supported, A first.  Returns (partners, interfaces, lambda = K_B / kA, exact u)."""
    keff = kB * kG / (kB + kG)
    f0 = -kB / (kB + kG) * P
    A = LinearPartner("A", {"i": NODE}, kA * np.eye(2))
    B = LinearPartner("B", {"i": NODE}, keff * np.eye(2), f0=f0)
    exact = -f0 / (kA + keff)
    return {"A": A, "B": B}, [Interface("i", "A", "B")], keff / kA, exact


def spd(n, rng, scale=1.0):
    M = rng.standard_normal((n, n))
    return scale * (M @ M.T + n * np.eye(n))


def laplacian(n, rng, scale=1.0):
    """Stiffness of a free body: a weighted complete spring graph on ``n`` nodes, in 2D."""
    w = rng.uniform(0.5, 1.5, (n, n))
    w = np.triu(w, 1) + np.triu(w, 1).T
    L = np.diag(w.sum(axis=1)) - w
    return scale * np.kron(L, np.eye(2))


def line_nodes(n, y):
    return np.column_stack([np.linspace(0.0, 1.0, n), np.full(n, y)])


def multi_node_model(n=4, seed=3, scale_b=1.0):
    """A supported (random SPD), B free (spring graph) and loaded; ``n`` interface nodes."""
    rng = np.random.default_rng(seed)
    nodes = {"i": line_nodes(n, 0.0)}
    KA, KB = spd(2 * n, rng), laplacian(n, rng, scale_b)
    f0B = rng.standard_normal(2 * n)
    A = LinearPartner("A", nodes, KA)
    B = LinearPartner("B", nodes, KB, f0=f0B, supported=False)
    exact = np.linalg.solve(KA + KB, -f0B).reshape(n, 2)
    lam = np.sort(np.linalg.eigvals(np.linalg.solve(KA, KB)).real)
    return {"A": A, "B": B}, [Interface("i", "A", "B")], exact, lam


def run(partners, interfaces, accelerator, **kwargs):
    seq = solving_sequence_of(partners, interfaces)
    return couple(partners, interfaces, seq, accelerator, **kwargs)


def u_of(result, key, name):
    return result.states[key][name].u


def rel_err(u, exact):
    return np.linalg.norm(u - exact) / np.linalg.norm(exact)


# --- (i) two springs in series ----------------------------------------------------------------


def test_free_spring_constant_relaxation_iteration_count():
    partners, interfaces = free_spring_model(kA=4.0)
    alpha = 0.5
    result = run(partners, interfaces, Constant(alpha), tolerance=TOL)
    assert result.converged
    # The Neumann answer is P / kA at every iteration, so eq. 24 is exactly (1 - alpha)^(k-1).
    predicted = 1 + int(np.ceil(np.log(TOL) / np.log(1 - alpha)))
    assert result.iterations == predicted
    np.testing.assert_allclose(result.residuals, (1 - alpha) ** np.arange(predicted), rtol=1e-12)
    assert rel_err(u_of(result, "i", "A"), P / 4.0) < 1e-14
    assert rel_err(u_of(result, "i", "B"), P / 4.0) < 10 * TOL


@pytest.mark.parametrize("acc", [Constant(1.0), Aitken(), IQNILS()], ids=type)
def test_free_spring_answer(acc):
    partners, interfaces = free_spring_model(kA=4.0)
    result = run(partners, interfaces, acc, tolerance=TOL)
    assert result.converged and result.iterations <= 3
    assert rel_err(u_of(result, "i", "B"), P / 4.0) < 10 * TOL


@pytest.mark.parametrize("alpha", [0.15, 0.2, 0.25])
def test_grounded_spring_contraction_matches_analysis(alpha):
    partners, interfaces, lam, exact = grounded_spring_model()
    rate = abs(1.0 - alpha * (1.0 + lam))
    result = run(partners, interfaces, Constant(alpha), tolerance=1e-8, max_iterations=200)
    assert result.converged
    norms = np.array([h["residual_norm"] for h in result.history])
    np.testing.assert_allclose(norms[1:6] / norms[:5], rate, rtol=1e-9)
    # eq. 24 at iteration k + 1 is rate^k (1 + lam) / |1 + lam s^k| with s = 1 - alpha (1 + lam)
    predicted = 1 + int(np.ceil(np.log(1e-8 / (1.0 + lam)) / np.log(rate)))
    assert abs(result.iterations - predicted) <= 1
    assert rel_err(u_of(result, "i", "B"), exact) < 1e-7


@pytest.mark.parametrize("acc", [Aitken(), IQNILS()], ids=type)
def test_grounded_spring_accelerated(acc):
    partners, interfaces, lam, exact = grounded_spring_model()
    assert lam > 1.0  # plain substitution would diverge
    result = run(partners, interfaces, acc, tolerance=TOL)
    assert result.converged and result.iterations <= 4
    assert rel_err(u_of(result, "i", "B"), exact) < 10 * TOL


def test_multi_node_constant_relaxation_rate():
    partners, interfaces, exact, lam = multi_node_model(n=4)
    alpha = 2.0 / (2.0 + lam[0] + lam[-1])
    rate = (lam[-1] - lam[0]) / (2.0 + lam[0] + lam[-1])
    result = run(partners, interfaces, Constant(alpha), tolerance=1e-10, max_iterations=500)
    assert result.converged
    norms = np.array([h["residual_norm"] for h in result.history])
    observed = (norms[-2] / norms[-12]) ** (1 / 10)
    assert observed == pytest.approx(rate, rel=0.05)
    assert rel_err(u_of(result, "i", "B"), exact) < 1e-8


@pytest.mark.parametrize(
    ("acc", "limit"), [(Aitken(), 40), (IQNILS(), 8 + 2)], ids=["aitken", "iqn"]
)
def test_multi_node_accelerated(acc, limit):
    partners, interfaces, exact, lam = multi_node_model(n=4, scale_b=3.0)
    assert lam[-1] > 1.0
    result = run(partners, interfaces, acc, tolerance=TOL)
    assert result.converged and result.iterations <= limit
    assert rel_err(u_of(result, "i", "B"), exact) < 10 * TOL
    assert rel_err(u_of(result, "i", "A"), exact) < 10 * TOL


def test_iqnils_multi_node_exact_in_n_plus_two_iterations():
    partners, interfaces, exact, lam = multi_node_model(n=5, seed=11, scale_b=5.0)
    result = run(partners, interfaces, IQNILS(), tolerance=1e-9)
    assert result.converged and result.iterations <= 10 + 2
    assert rel_err(u_of(result, "i", "B"), exact) < 1e-8


# --- (ii) prescribed motion ------------------------------------------------------------------


def test_prescribed_motion_partner():
    u0 = np.array([[0.1, -0.2], [0.3, 0.0]])
    nodes = line_nodes(2, 0.0)
    rng = np.random.default_rng(1)
    partners = {
        "R": Prescribed("R", "i", nodes, u0),
        "B": LinearPartner(
            "B", {"i": nodes}, laplacian(2, rng), f0=rng.standard_normal(4), supported=False
        ),
    }
    interfaces = [Interface("i", "R", "B")]
    result = run(partners, interfaces, Constant(1.0), tolerance=TOL)
    assert result.converged and result.iterations == 2
    np.testing.assert_array_equal(u_of(result, "i", "B"), u0)
    for acc in (Aitken(), IQNILS()):
        assert run(partners, interfaces, acc, tolerance=TOL).iterations <= 3
    warm = run(partners, interfaces, IQNILS(), tolerance=TOL, initial={"i": u0})
    assert warm.converged and warm.iterations == 1


# --- (iii) three subdomains in a chain -------------------------------------------------------


def chain_model(seed=5):
    """A (free, loaded) - B (free) - C (supported): interfaces ab (3 nodes), bc (4 nodes)."""
    rng = np.random.default_rng(seed)
    ab, bc = line_nodes(3, 1.0), line_nodes(4, 0.0)
    KA, KB, KC = laplacian(3, rng), laplacian(7, rng, 2.0), spd(8, rng)
    f0A, f0B = rng.standard_normal(6), rng.standard_normal(14)
    partners = {
        "A": LinearPartner("A", {"ab": ab}, KA, f0=f0A, supported=False),
        "B": LinearPartner("B", {"ab": ab, "bc": bc}, KB, f0=f0B, supported=False),
        "C": LinearPartner("C", {"bc": bc}, KC),
    }
    interfaces = [Interface("ab", "A", "B"), Interface("bc", "B", "C")]
    K = KB.copy()
    K[:6, :6] += KA
    K[6:, 6:] += KC
    f0 = f0B.copy()
    f0[:6] += f0A
    exact = np.linalg.solve(K, -f0)
    return partners, interfaces, exact[:6].reshape(3, 2), exact[6:].reshape(4, 2)


@pytest.mark.parametrize(("acc", "limit"), [(IQNILS(), 16), (Aitken(), 60)], ids=["iqn", "aitken"])
def test_three_subdomain_chain(acc, limit):
    partners, interfaces, u_ab, u_bc = chain_model()
    seq = solving_sequence_of(partners, interfaces)
    assert seq.solve_order == ["A", "B", "C"]
    result = couple(partners, interfaces, seq, acc, tolerance=TOL, max_iterations=100)
    assert result.converged and result.iterations <= limit
    assert rel_err(u_of(result, "ab", "A"), u_ab) < 10 * TOL
    assert rel_err(u_of(result, "bc", "C"), u_bc) < 10 * TOL
    # each partner solved once per iteration: no repeated solve at the turning point
    assert result.solves == {name: result.iterations for name in "ABC"}


# --- (iv) no convergence within max_iterations -----------------------------------------------


def test_not_converged_returns_history():
    partners, interfaces = free_spring_model()
    result = run(partners, interfaces, Constant(0.1), tolerance=TOL, max_iterations=5)
    assert not result.converged
    assert result.iterations == 5
    assert len(result.residuals) == len(result.force_residuals) == len(result.history) == 5
    assert result.status == "max_iterations"
    data = json.loads(json.dumps(result.to_dict()))
    assert data["converged"] is False and data["iterations"] == 5


# --- (v) divergence ----------------------------------------------------------------------------


def test_divergence_raises_with_partial_result():
    partners, interfaces, lam, _ = grounded_spring_model()
    alpha = 1.0
    assert abs(1 - alpha * (1 + lam)) > 1
    with pytest.raises(SolverError, match="diverg") as err:
        run(partners, interfaces, Constant(alpha), tolerance=TOL, max_iterations=50)
    partial = err.value.result
    assert isinstance(partial, Result)
    assert not partial.converged and partial.status == "diverged"
    assert 2 < partial.iterations < 50
    assert len(partial.residuals) == partial.iterations
    assert "iteration" in str(err.value)
    norms = [h["residual_norm"] for h in partial.history]
    assert norms[-1] > 1e4 * min(norms)


def test_partner_failure_gets_partial_result():
    partners, interfaces, _, _ = grounded_spring_model()

    class Failing(LinearPartner):
        def solve(self, conditions):
            if self.calls >= 1:
                raise SolverError(f"partner '{self.name}' failed")
            return super().solve(conditions)

    old = partners["A"]
    partners["A"] = Failing("A", old.nodes, old.K)
    with pytest.raises(SolverError, match="'A'") as err:
        run(partners, interfaces, Constant(0.5), tolerance=TOL)
    assert err.value.result.iterations == 1
    assert err.value.result.solves == {"A": 1, "B": 2}
    assert err.value.result.status == "failed"


def test_non_finite_partner_answer():
    partners, interfaces = free_spring_model()
    partners["B"].f0 = np.array([np.nan, 0.0])
    with pytest.raises(SolverError, match="'B'") as err:
        run(partners, interfaces, Constant(0.5), tolerance=TOL)
    assert err.value.result is not None


# --- (vi) action and reaction; final state consistency ---------------------------------------


@pytest.mark.parametrize("beta", [1.0, 0.6])
def test_action_reaction_and_final_state(beta):
    partners, interfaces, exact, _ = multi_node_model(n=3, seed=4, scale_b=2.0)
    result = run(partners, interfaces, IQNILS(), tolerance=1e-8, beta=beta, max_iterations=100)
    assert result.converged
    fa, fb = result.states["i"]["A"].f, result.states["i"]["B"].f
    scale = np.linalg.norm(fa)
    assert np.linalg.norm(fa + fb) <= (1e-12 if beta == 1.0 else 1e-6) * scale
    assert result.force_residuals[-1] == pytest.approx(
        np.linalg.norm(fa + fb) / max(np.linalg.norm(fa), np.linalg.norm(fb)), abs=1e-15
    )
    assert rel_err(result.states["i"]["B"].u, exact) < 1e-6
    # the returned states are exactly those of the partners' last solves
    for name in ("A", "B"):
        last = partners[name].last_states["i"]
        np.testing.assert_array_equal(result.states["i"][name].u, last.u)
        np.testing.assert_array_equal(result.states["i"][name].f, last.f)
    kind, values = partners["B"].last_conditions["i"]
    assert kind == DIRICHLET
    np.testing.assert_array_equal(values, result.states["i"]["B"].u)


# --- (vii) invalid input -----------------------------------------------------------------------


@pytest.mark.parametrize("alpha", [0.0, 1.5])
def test_invalid_alpha(alpha):
    with pytest.raises(ModelError, match=f"alpha.*{alpha}"):
        Constant(alpha)


@pytest.mark.parametrize("beta", [-1.0, 0.0, 1.5])
def test_invalid_beta(beta):
    partners, interfaces = free_spring_model()
    with pytest.raises(ModelError, match=r"beta.*" + str(beta).replace(".", r"\.")):
        run(partners, interfaces, Constant(0.5), beta=beta)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": -1.0}, "tolerance"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"initial": {"zz": np.zeros((1, 2))}}, "'zz'"),
        ({"initial": {"i": np.zeros((2, 2))}}, "'i'"),
    ],
)
def test_invalid_loop_parameters(kwargs, name):
    partners, interfaces = free_spring_model()
    with pytest.raises(ModelError, match=name):
        run(partners, interfaces, Constant(0.5), **kwargs)


def test_mismatched_interface_nodes():
    partners, interfaces = free_spring_model()
    partners["B"].nodes["i"] = NODE + 0.5
    with pytest.raises(ModelError, match="'i'"):
        run(partners, interfaces, Constant(0.5))
    partners["B"].nodes["i"] = line_nodes(2, 0.0)
    with pytest.raises(ModelError, match="'i'.*'B'|'B'.*'i'"):
        run(partners, interfaces, Constant(0.5))


def test_sequence_must_match_partners():
    partners, interfaces = free_spring_model()
    seq = solving_sequence({"A": True, "B": False, "C": True}, interfaces)
    with pytest.raises(ModelError, match="'C'"):
        couple(partners, interfaces, seq, Constant(0.5))
    wrong = solving_sequence({"A": False, "B": True}, interfaces)  # B as Neumann side is fine
    assert wrong.neumann_side("i") == "B"
    with pytest.raises(ModelError, match="'j'"):
        couple(partners, [Interface("i", "A", "B"), Interface("j", "A", "B")], wrong, Constant(0.5))


# --- bookkeeping: progress, costs, load steps, unchanged inputs ---------------------------------


def test_progress_and_costs():
    partners, interfaces, _, _ = grounded_spring_model()
    events = []
    result = run(partners, interfaces, Aitken(), tolerance=TOL, progress=events.append)
    solves = [e for e in events if e["event"] == "solve"]
    iters = [e for e in events if e["event"] == "iteration"]
    assert len(iters) == result.iterations
    assert len(solves) == sum(result.solves.values())
    assert [e["partner"] for e in solves[:2]] == ["B", "A"]
    assert [e["residual"] for e in iters] == result.residuals
    assert len(result.costs["A"]) == result.solves["A"]
    assert result.costs["A"][0]["steps"] == 1 and result.costs["A"][0]["iteration"] == 1
    data = json.loads(json.dumps(result.to_dict()))
    assert data["sequence"]["solve_order"] == ["B", "A"]
    assert data["accelerator"]["type"] == "aitken"


def test_progress_event_keys():
    # The keys documented in couple(): consumers build typed events from them.
    partners, interfaces, _, _ = grounded_spring_model()
    events = []
    result = run(
        partners, interfaces, Aitken(), tolerance=TOL, max_iterations=40, progress=events.append
    )
    solve_keys = {"event", "iteration", "partner", "seconds"}
    iteration_keys = {
        "event",
        "iteration",
        "residual",
        "residual_norm",
        "force_residual",
        "converged",
        "tolerance",
        "max_iterations",
    }
    assert {frozenset(e) for e in events} == {frozenset(solve_keys), frozenset(iteration_keys)}
    iters = [e for e in events if e["event"] == "iteration"]
    assert [e["iteration"] for e in iters] == list(range(1, result.iterations + 1))
    assert all(e["tolerance"] == TOL and e["max_iterations"] == 40 for e in iters)
    assert [e["force_residual"] for e in iters] == result.force_residuals
    assert [e["residual_norm"] for e in iters] == [h["residual_norm"] for h in result.history]
    assert [e["converged"] for e in iters] == [False] * (result.iterations - 1) + [True]
    for e in events:
        if e["event"] == "solve":
            assert e["partner"] in partners and e["seconds"] >= 0.0


def test_reuse_across_load_steps():
    partners, interfaces, exact, _ = multi_node_model(n=4, seed=8, scale_b=4.0)
    seq = solving_sequence_of(partners, interfaces)
    acc = IQNILS(reuse=1)
    first = couple(partners, interfaces, seq, acc, tolerance=1e-8)
    partners["B"].f0 = 2.0 * partners["B"].f0  # next load step: doubled load
    second = couple(partners, interfaces, seq, acc, tolerance=1e-8)
    assert first.converged and second.converged
    assert second.iterations < first.iterations
    assert rel_err(u_of(second, "i", "B"), 2.0 * exact) < 1e-6


def test_zero_load_converges_at_once():
    partners, interfaces = free_spring_model()
    partners["B"].f0 = np.zeros(2)
    result = run(partners, interfaces, IQNILS(), tolerance=TOL)
    assert result.converged and result.iterations == 1 and result.residuals == [0.0]


def test_partner_without_interfaces_is_solved_once():
    partners, interfaces, _, _ = grounded_spring_model()
    partners["Z"] = LinearPartner("Z", {}, np.zeros((0, 0)))
    seq = solving_sequence_of(partners, interfaces)
    result = couple(partners, interfaces, seq, Constant(0.3), tolerance=TOL)
    assert result.iterations > 2
    assert result.solves["Z"] == 1 and partners["Z"].calls == 1


def test_unchanged_neumann_input_is_not_solved_again():
    # B is statically determinate: it hands A the same force P every iteration, so A is
    # solved once and its answer reused.
    partners, interfaces = free_spring_model()
    result = run(partners, interfaces, Constant(0.5), tolerance=TOL)
    assert result.converged
    assert result.solves == {"B": result.iterations, "A": 1}
    assert result.history[1]["skipped"] == ["A"]


def test_no_interfaces_single_partner():
    partners = {"Z": LinearPartner("Z", {}, np.zeros((0, 0)))}
    result = couple(partners, [], solving_sequence_of(partners, []), IQNILS())
    assert result.converged and result.iterations == 1 and result.solves == {"Z": 1}
