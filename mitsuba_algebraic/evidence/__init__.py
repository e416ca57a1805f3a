"""Evidence tools: the float64 reference intersector, ray batches, the round-robin timer, the
side-by-side comparison and the marching-cubes mesh peer.

Not needed to render: nothing is imported here (``from mitsuba_algebraic.evidence import reference``).
"""
