"""Evaluators of the generated functions. Each backend answers ``call(name, *inputs)`` with the
same names, shapes and results; :class:`coopgen.model.Model` validates inputs before calling."""
