//! Grid MDPs: problem, solver and policy.
