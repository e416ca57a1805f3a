"""The Mitsuba plugins: the ``algebraic`` shape, the scene queries that trace it, the integrators.

The only modules that need a Mitsuba variant at import. :func:`mitsuba_algebraic.register` imports
them (and re-binds them after ``mi.set_variant``); nothing is imported here.
"""
