"""The direct Clarabel re-solve of a parametrised CVXPY problem: the one part of ``convex-bspline`` that reaches
into CVXPY's internals (its compiled parameter-to-data map and its Clarabel interface's cone and status
tables), kept apart so that a CVXPY upgrade that moves them breaks one file. ``backend="cvxpy"`` of the
method solves the same problem through CVXPY's public ``problem.solve`` instead (tests/test_convex_bspline.py
checks that both give the same splines).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DirectClarabel"]


class DirectClarabel:
    """Re-solve path of a parametrised convex program (``program.ConvexProgram``) without CVXPY's per-solve work
    (parameter validation, sparse re-assembly, solution unpacking).

    CVXPY compiles the DPP problem once (``get_problem_data``); its conic form is min 1/2 x'Px + q'x subject to A x
    + s = b, s in the cones, with P and q constant here and the non-zeros of [A | b] a linear map (CVXPY's
    reduced parameter tensor T) of the parameter vector. A fixed sparsity pattern (explicit zeros kept) lets one
    Clarabel solver be built on the first solve and updated in place (``update(A=, b=)``, presolve off) for
    every later one: no re-allocation, no new symbolic factorisation. The problem solved is exactly the one
    ``problem.solve(solver=CLARABEL)`` solves (same data, same solver; Clarabel keeps the first data's
    equilibration scaling, which changes the iterates, not the problem)."""

    def __init__(self, problem, z):
        """``problem``: the parametrised (DPP) CVXPY problem; ``z``: its variable whose columns ``z_cols``
        name (the control points); a variable named "a" (the free end offsets) gets ``a_cols``."""
        import clarabel
        import cvxpy as cp
        import scipy.sparse as sp
        from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import CLARABEL, dims_to_solver_cones

        data, _, _ = problem.get_problem_data(cp.CLARABEL)
        pp = data["param_prob"]
        nvar = pp.x.size
        ra = pp.reduced_A
        ra.cache(keep_zeros=True)
        indices, indptr, (m, ncol) = ra.problem_data_index
        if ncol != nvar + 1 or pp.reduced_P.matrix_data[:, :-1].count_nonzero() or \
                pp.q[:, :-1].count_nonzero():
            raise RuntimeError("unexpected conic form: P and q must not depend on the parameters")
        self.T = sp.csr_matrix(ra.reduced_mat)
        self.nnz_a = int(indptr[nvar])
        self.A_index = (np.asarray(indices[:self.nnz_a]), np.asarray(indptr[:nvar + 1]), (m, nvar))
        self.b_rows = np.asarray(indices[self.nnz_a:])
        self.m = m
        self.layout = [(par, pp.param_id_to_col[par.id], pp.param_id_to_size[par.id])
                       for par in problem.parameters()]
        self.vec = np.zeros(pp.total_param_size + 1)
        self.vec[pp.param_id_to_col[-1]] = 1.0  # the constant column (CVXPY's CONSTANT_ID = -1)
        P, q, _, _, _ = pp.apply_parameters(quad_obj=True)
        self.P, self.q = sp.triu(sp.csc_matrix(P)).tocsc(), np.asarray(q, dtype=float)
        self.cones = dims_to_solver_cones(data["dims"])
        cols = {v.id: (pp.var_id_to_col[v.id], v.size) for v in pp.variables}
        z0, nz = cols[z.id]
        self.z_cols = np.arange(z0, z0 + nz)
        a_cols = [c for v in pp.variables if v.name() == "a" for c in [cols[v.id]]]
        self.a_cols = np.arange(a_cols[0][0], a_cols[0][0] + a_cols[0][1]) if a_cols else None
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # data updates need the unreduced problem
        # no iterative refinement of the KKT solves (its effect on time and results: results/convex-bspline.md);
        # the certificate is re-checked on the result
        settings.iterative_refinement_enable = False
        self.settings, self._clarabel, self.solver = settings, clarabel, None
        self.status_map = dict(CLARABEL.STATUS_MAP)

    def solve(self, values: dict) -> tuple[np.ndarray | None, str]:
        """(primal x or None, Clarabel's status) for the parameter ``values`` ({Parameter: array})."""
        vec = self.vec
        for par, col, size in self.layout:
            vec[col:col + size] = np.asarray(values[par], dtype=float).ravel(order="F")
        flat = self.T @ vec
        a_data = -flat[:self.nnz_a]  # CVXPY's form is A x + b in K; Clarabel's A x + s = b: A -> -A
        b = np.zeros(self.m)
        b[self.b_rows] = flat[self.nnz_a:]
        if self.solver is None:
            import scipy.sparse as sp

            A = sp.csc_matrix((a_data, *self.A_index[:2]), shape=self.A_index[2])
            self.solver = self._clarabel.DefaultSolver(self.P, self.q, A, b, self.cones, self.settings)
        else:
            self.solver.update(A=a_data, b=b)
        sol = self.solver.solve()
        status = self.status_map.get(str(sol.status), "solver_error")  # CVXPY's names, as problem.status
        if status != "optimal":
            return None, status
        return np.asarray(sol.x, dtype=float), status
