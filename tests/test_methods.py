"""methods: the option types per root finder, their validation, the flat form (method_from), the
one-string form (parse/label) and the listings of accepted names (from the registries)."""
import numpy as np
import pytest

from mitsuba_algebraic import bases as basis_module
from mitsuba_algebraic import settings
from mitsuba_algebraic.intersect import methods, segments


def test_default_is_the_certified_isolator_with_adaptive_segments():
    m = methods.method_from()
    assert type(m) is methods.Isolate
    assert (m.root_finder, m.basis, m.segments) == ("isolate", "bernstein", "adaptive")
    assert methods.method_from(root_finder="isolate") == m
    assert methods.method_from(root_finder="isolate", basis="bernstein") == m  # explicit bernstein is fine
    assert methods.method_from(segments="uniform") == methods.Isolate(segments="uniform")


def test_paper_methods_keep_their_flat_spelling():
    assert methods.method_from(basis="chebyshev") == methods.March()
    assert methods.method_from(basis="monomial", segments="single") == methods.March(basis="monomial",
                                                                                     segments="single")
    assert methods.method_from(basis="bernstein") == methods.March(basis="bernstein")  # the march, as before
    assert methods.method_from(basis="direct") == methods.Direct()
    assert methods.method_from(basis="direct", root_finder="march", step=0.002) == methods.Direct(step=0.002)
    assert methods.method_from(step=0.01) == methods.March(step=0.01)


def test_march_defaults_are_the_papers():
    m = methods.March()
    assert (m.root_finder, m.basis, m.segments, m.segment_length, m.max_segments, m.step) == \
        ("march", "chebyshev", "uniform", 1.0, 10, 0.005)
    assert methods.Direct().step == settings.DEFAULT_STEP and methods.Direct().root_finder == "march"
    with pytest.raises(AttributeError):
        m.step = 0.1  # frozen


@pytest.mark.parametrize("kwargs,words", [
    (dict(root_finder="isolate", step=0.3), ["'step'", "root_finder='isolate'", "root_finder='march'",
                                              "basis='direct'"]),
    (dict(basis="direct", segments="single"), ["'segments'", "basis='direct'", "root_finder='isolate'"]),
    (dict(basis="direct", max_segments=4), ["'max_segments'", "basis='direct'"]),
    (dict(root_finder="isolate", basis="chebyshev"), ["basis='chebyshev'", "isolate", "bernstein"]),
    (dict(root_finder="isolate", basis="direct"), ["basis='direct'", "isolate"]),
    (dict(basis="chebyshev", segments="adaptive"), ["segments='adaptive'", "root_finder='isolate'", "single"]),
    (dict(segments="adaptive", segment_length=0.5), ["'segment_length'", "adaptive", "uniform"]),
    (dict(max_segments=4), ["'max_segments'", "adaptive"]),
])
def test_a_parameter_of_another_root_finder_is_refused_naming_its_owner(kwargs, words):
    with pytest.raises(ValueError) as info:
        methods.method_from(**kwargs)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize("kwargs,exc,words", [
    (dict(basis="hermite"), ValueError, ["basis", "chebyshev", "direct"]),
    (dict(basis="chebyshev", segments="octree"), ValueError, ["segments", "uniform", "single"]),
    (dict(segments="octree"), ValueError, ["segments", "adaptive", "uniform"]),
    (dict(root_finder="newton"), ValueError, ["root_finder", "march", "isolate"]),
    (dict(colour="red"), ValueError, ["colour", "step"]),
    (dict(basis="chebyshev", segment_length=0.0), ValueError, ["segment_length"]),
    (dict(segments="uniform", segment_length=float("nan")), ValueError, ["segment_length"]),
    (dict(step=-0.005), ValueError, ["step"]),
    (dict(basis="direct", step=float("inf")), ValueError, ["step"]),
    (dict(basis="chebyshev", max_segments=0), ValueError, ["max_segments"]),
    (dict(basis=3), TypeError, ["basis"]),
    (dict(step="0.005"), TypeError, ["step"]),
    (dict(segments="uniform", segment_length=True), TypeError, ["segment_length"]),
    (dict(basis="chebyshev", max_segments=2.0), TypeError, ["max_segments"]),
])
def test_bad_values_are_refused_naming_the_parameter(kwargs, exc, words):
    with pytest.raises(exc) as info:
        methods.method_from(**kwargs)
    for word in words:
        assert word in str(info.value)


def test_option_types_validate_when_built_directly():
    with pytest.raises(TypeError):
        methods.Isolate(step=0.1)  # not a field of the isolator
    with pytest.raises(ValueError, match="adaptive"):
        methods.March(segments="adaptive")
    with pytest.raises(ValueError, match="segment_length"):
        methods.Isolate(segment_length=0.5)  # adaptive chooses its own segments
    assert methods.Isolate(segments="uniform", segment_length=0.5).segment_length == 0.5


def test_numpy_numbers_become_python_types():
    m = methods.March(segment_length=np.float32(0.5), max_segments=np.int64(4), step=1)
    assert (m.segment_length, m.max_segments, m.step) == (0.5, 4, 1.0)
    assert type(m.max_segments) is int and type(m.step) is float


def test_listings_come_from_the_registries():
    assert methods.root_finders() == ("march", "isolate")
    assert methods.basis_choices() == basis_module.names() + ("direct",)
    assert methods.basis_choices("isolate") == ("bernstein",)
    assert methods.segment_choices("march") == segments.names()
    assert methods.segment_choices("isolate") == ("adaptive",) + segments.names()
    assert set(methods.PARAMETERS) == {n for c in methods.option_types() for n in c.parameter_names()}


def test_a_new_basis_is_accepted_by_name():
    @basis_module.register
    class Probe(basis_module.Basis):
        name = "probe_basis"

    try:
        assert "probe_basis" in methods.basis_choices("march")
        assert methods.method_from(basis="probe_basis").basis == "probe_basis"
    finally:
        basis_module.unregister(Probe)
    assert "probe_basis" not in methods.basis_choices()
    with pytest.raises(TypeError, match="subclass of"):
        basis_module.register(int)


@pytest.mark.parametrize("spec,expected", [
    ("isolate", methods.Isolate()),
    ("isolate/uniform/max_segments=4", methods.Isolate(segments="uniform", max_segments=4)),
    ("bernstein/adaptive/root_finder=isolate", methods.Isolate()),
    ("chebyshev/uniform", methods.March()),
    ("bernstein/single", methods.March(basis="bernstein", segments="single")),
    ("direct/step=0.002", methods.Direct(step=0.002)),
    ("march", methods.March()),
])
def test_spec_strings_parse_and_label_round_trips(spec, expected):
    assert methods.parse(spec) == expected
    assert methods.parse(methods.label(expected)) == expected


@pytest.mark.parametrize("spec,words", [
    ("isolate/step=0.01", ["step", "isolate", "march"]),
    ("direct/single", ["segments", "direct"]),
    ("chebyshev/adaptive", ["adaptive", "isolate"]),
    ("isolate/uniform/step=__import__", ["step", "decimal"]),
    ("", ["first field"]),
])
def test_bad_spec_strings_name_the_field(spec, words):
    with pytest.raises(ValueError) as info:
        methods.parse(spec)
    for word in words:
        assert word in str(info.value)
