# solvers tests
