"""The GA's side of the search: the pymoo problem, its operators and the algorithm.

Genes are categorical PSC indices: the initial population is uniform over the C(n, m)
categories, crossover is uniform (each gene copied from one parent, never averaged) and
mutation resets a gene to a different category with probability ``mutation`` (default 1/K).
pymoo's GA ranks by constraint violation first, then by objective (feasibility first), with
tournament selection on the same rule, elitist survival and duplicate elimination. The whole
population of a generation is scored by one batched call.

With real genes beside the sequence (``space``: gains, switching instants) the GA is
mixed-variable: one vector per individual, K PSC indices, then the real genes in [0, 1]
(``space.SearchSpace``). The integer part keeps the paper GA's operators (uniform crossover,
categorical mutation); the real part gets simulated binary crossover and polynomial mutation
(pymoo's ``cross_sbx`` and ``mut_pm``), the usual pair for bounded reals.
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA, comp_by_cv_and_fitness
from pymoo.core.crossover import Crossover
from pymoo.core.mutation import Mutation
from pymoo.core.problem import Problem
from pymoo.core.sampling import Sampling
from pymoo.operators.crossover.sbx import cross_sbx
from pymoo.operators.crossover.ux import UniformCrossover
from pymoo.operators.mutation.pm import mut_pm
from pymoo.operators.sampling.rnd import IntegerRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection

from ..results import Generation
from ..scenario import Scenario
from ..sim.engines import Engine
from ..sim.objectives import Evaluation, ObjectiveSettings, evaluate


class CategoricalMutation(Mutation):
    """Each gene, with probability ``prob_var``, becomes a uniformly drawn *other* category."""

    def __init__(self, n_categories: int, prob_var: float):
        super().__init__(prob=1.0)
        self.n_categories, self.rate = int(n_categories), float(prob_var)

    def _do(self, problem, X, random_state=None, **kwargs):
        X = np.asarray(X).copy()
        if self.n_categories < 2:
            return X
        hit = random_state.random(X.shape) < self.rate
        shift = random_state.integers(1, self.n_categories, size=X.shape)
        X[hit] = (X[hit] + shift[hit]) % self.n_categories
        return X


class MixedSampling(Sampling):
    """K integer genes uniform over the C categories, then D reals uniform in [0, 1]; the first
    individual's reals are ``neutral`` (the scenario's own gains and the paper's equal
    segments), so a paper sequence with the paper's gains can be reached from the first
    population."""

    def __init__(self, K: int, n_psc: int, neutral: np.ndarray):
        super().__init__()
        self.K, self.C, self.neutral = int(K), int(n_psc), np.asarray(neutral, dtype=float)

    def _do(self, problem, n_samples, random_state=None, **kwargs):
        X = np.empty((n_samples, problem.n_var))
        X[:, : self.K] = random_state.integers(0, self.C, (n_samples, self.K))
        X[:, self.K :] = random_state.random((n_samples, problem.n_var - self.K))
        if n_samples:  # the scenario's own gains and (where N/K allows it exactly) equal segments
            X[0, self.K :] = self.neutral
        return X


class MixedCrossover(Crossover):
    """Uniform crossover of the integer genes (with probability ``prob``, as the paper GA), SBX of
    the reals (η = ``eta``, each variable with probability 1/2)."""

    def __init__(self, K: int, prob: float, eta: float = 15.0):
        super().__init__(2, 2, prob=1.0)
        self.K, self.rate, self.eta = int(K), float(prob), float(eta)

    def _do(self, problem, X, random_state=None, **kwargs):
        _, n_matings, n_var = X.shape
        Q = np.array(X, dtype=float, copy=True)
        K = self.K
        do = random_state.random(n_matings) < self.rate
        mask = (random_state.random((n_matings, K)) < 0.5) & do[:, None]
        Q[0, :, :K] = np.where(mask, X[1, :, :K], X[0, :, :K])
        Q[1, :, :K] = np.where(mask, X[0, :, :K], X[1, :, :K])
        if n_var > K:
            D = n_var - K
            ones = np.ones((n_matings, 1))
            R = cross_sbx(
                X[:, :, K:].astype(float),
                np.zeros(D),
                np.ones(D),
                self.eta * ones,
                0.5 * ones,
                0.5 * ones,
                random_state=random_state,
            )
            Q[:, do, K:] = R[:, do]
        return Q


class MixedMutation(Mutation):
    """Categorical mutation of the integer genes (rate ``int_rate``: a gene becomes another
    category) and polynomial mutation of the reals (rate ``real_rate`` per variable, η = ``eta``)."""

    def __init__(self, K: int, n_psc: int, int_rate: float, real_rate: float, eta: float = 20.0):
        super().__init__(prob=1.0)
        self.K, self.C = int(K), int(n_psc)
        self.int_rate, self.real_rate, self.eta = float(int_rate), float(real_rate), float(eta)

    def _do(self, problem, X, random_state=None, **kwargs):
        X = np.array(X, dtype=float, copy=True)
        K = self.K
        if self.C >= 2:
            ints = X[:, :K]
            hit = random_state.random(ints.shape) < self.int_rate
            shift = random_state.integers(1, self.C, size=ints.shape)
            ints[hit] = (ints[hit] + shift[hit]) % self.C
            X[:, :K] = ints
        if X.shape[1] > K:
            D = X.shape[1] - K
            ones = np.ones(len(X))
            X[:, K:] = mut_pm(
                X[:, K:],
                np.zeros(D),
                np.ones(D),
                self.eta * ones,
                self.real_rate * ones,
                at_least_once=False,
                random_state=random_state,
            )
        return X


class SwitchingProblem(Problem):
    """pymoo problem: K integer genes in 0..C−1 (then the D real genes in [0, 1] of
    ``scenario.space``, if any), objective F, inequality constraints G ≤ 0."""

    def __init__(self, scenario: Scenario, engine: Engine):
        self.scenario, self.engine = scenario, engine
        self.rollouts = 0
        self.diverged = 0
        K, D = scenario.segments, scenario.space.n_ga_real
        if D == 0:
            bounds = {"xl": 0, "xu": scenario.n_psc - 1, "vtype": int}
        else:
            bounds = {"xl": np.zeros(K + D), "xu": np.r_[np.full(K, scenario.n_psc - 1.0), np.ones(D)], "vtype": float}
        super().__init__(n_var=K + D, n_obj=1, n_ieq_constr=scenario.objective.n_constraints, **bounds)

    def score(self, genes: np.ndarray, reals: np.ndarray | None) -> Evaluation:
        """Score rows (``stages.Scorer``), counting rollouts and divergences; ``reals=None`` in a
        space with real genes is the paper's path (the GA of ``search.ga_reals = false``)."""
        if reals is None and self.scenario.space.n_real:
            ev = evaluate(self.engine.score(self.scenario.check_genes(genes)), self.scenario.objective)
        else:
            ev = self.scenario.score(genes, self.engine, reals)
        self.rollouts += len(genes)
        self.diverged += int(ev.diverged.sum())
        return ev

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """A GA row (or rows) as (genes (·, K) int, reals (·, D) or None)."""
        X = np.atleast_2d(np.asarray(X))
        K = self.scenario.segments
        return X[:, :K].round().astype(np.intp), (X[:, K:].astype(float) if X.shape[1] > K else None)

    def _evaluate(self, X, out, *args, **kwargs):
        ev = self.score(*self.split(X))
        out["F"] = ev.objective[:, None]
        out["G"] = ev.G


def tournament(pop, P, random_state=None, **kwargs):
    """pymoo's GA tournament (feasibility first, then objective), as a picklable function."""
    return comp_by_cv_and_fitness(pop, P, random_state=random_state, **kwargs)


def build_algorithm(scenario: Scenario) -> GA:
    """pymoo's GA for the scenario: categorical operators on the sequence (the paper's search), or
    the mixed-variable ones when the GA also searches real genes."""
    ga, K, D = scenario.config.ga, scenario.segments, scenario.space.n_ga_real
    if D == 0:  # the paper's search
        return GA(
            pop_size=ga.population,
            sampling=IntegerRandomSampling(),
            selection=TournamentSelection(func_comp=tournament),
            crossover=UniformCrossover(prob=ga.crossover),
            mutation=CategoricalMutation(scenario.n_psc, ga.mutation_rate(K)),
            eliminate_duplicates=True,
        )
    return GA(
        pop_size=ga.population,
        sampling=MixedSampling(K, scenario.n_psc, scenario.space.neutral),
        selection=TournamentSelection(func_comp=tournament),
        crossover=MixedCrossover(K, ga.crossover),
        mutation=MixedMutation(K, scenario.n_psc, ga.mutation_rate(K), 1.0 / D),
        eliminate_duplicates=True,
    )


def history_line(algorithm: GA, generation: int) -> Generation:
    """The ``Generation`` line of the GA's population after ``generation`` generations."""
    pop = algorithm.pop
    F = pop.get("F")[:, 0]
    CV = pop.get("CV")[:, 0]
    feas = CV <= 0
    best = algorithm.opt[0]
    return Generation(
        generation=generation,
        evaluations=int(algorithm.evaluator.n_eval),
        best_fitness=float(best.F[0] if best.CV[0] <= 0 else ObjectiveSettings.infeasible_fitness(best.CV[0])),
        best_objective=float(best.F[0]),
        best_violation=float(best.CV[0]),
        feasible_fraction=float(feas.mean()),
        mean_objective_feasible=float(F[feas].mean()) if feas.any() else None,
    )
