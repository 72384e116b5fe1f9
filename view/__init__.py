"""The Rerun view of a run: the crane in 3D, interface signals C against P, command against achieved,
forces and running error norms, live during a run or from a recording."""
