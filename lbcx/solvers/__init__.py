"""Solvers apart from controllers: the CasADi NLPs (nlp), the convex twin on cvxpy and Clarabel
(convex), and CasADi functions compiled to C (compiled).  Controllers say what to decide; these
modules say how a solver is fed."""
