"""The parameter table, the case files, and bad input."""
import pytest

from frictionga_ros.core import params
from frictionga_ros.cli import main


def test_every_case_file_loads_and_uses_known_names():
    assert set(params.case_names()) == {"case1", "case2", "case3", "case4", "case5",
                                   "no_compensation", "recommended", "sensors"}
    for name in params.case_names():
        raw = params.read_params_file(params.config_dir() / f"{name}.yaml")
        assert set(raw) == {"/**"} and set(raw["/**"]) <= set(params.SPECS)
        p = params.load_case(name)
        assert p.case == name
    assert params.load_case("case2").noise_x1dot == 0.005
    assert params.load_case("case4").h_error == 0.01
    # the paper's cases keep the paper's law; the recommended one is kept apart
    assert all(params.load_case(c).compensation_law == "measured" for c in params.case_names()
               if c not in ("recommended", "sensors"))
    rec = params.load_case("recommended")
    assert (rec.learner, rec.compensation_law, rec.duration) == ("rls_dob", "desired", 20.0)


def test_defaults_are_the_papers():
    p = params.load_case("case1")
    assert (p.population, p.generations, p.dt, p.g_v, p.g_e) == (100, 50, 0.002, 50.0, 50.0)
    assert (p.crossover_probability, p.mutation_probability, p.delta1, p.delta2) == \
        (0.98, 0.002, 1.0, 0.01)
    assert p.samples == 5000


@pytest.mark.parametrize("name,value,words", [
    ("m1", -1.0, "'m1'"), ("crossover_probability", 1.5, "[0.0, 1.0]"),
    ("bits_mu", 0, "'bits_mu'"), ("dt", 0.0, "[1e-06, 0.1]"), ("dt", 1e-10, "'dt'"),
    ("friction_model", "sticky", "one of none, coulomb_viscous"),
    ("population", 2.5, "an integer"), ("elitism", "maybe", "true or false"),
])
def test_out_of_range_values_name_the_parameter(name, value, words):
    with pytest.raises(params.ParameterError) as err:
        params.validate({name: value})
    assert name in str(err.value) and words in str(err.value)


def test_unknown_names_and_cases():
    with pytest.raises(params.ParameterError, match="unknown parameter 'foo'"):
        params.validate({"foo": 1})
    with pytest.raises(params.ParameterError, match="unknown case 'case9'; known cases: case1"):
        params.load_case("case9")
    with pytest.raises(params.ParameterError, match="'mu_min' = 3.0 must be below 'mu_max'"):
        params.validate({"mu_min": 3.0})


def test_not_a_params_file(tmp_path):
    f = tmp_path / "x.yaml"
    f.write_text("just: text\n")
    with pytest.raises(params.ParameterError, match="not a ROS 2 parameter file"):
        params.load_case(str(f))


@pytest.mark.parametrize("argv,words", [
    (["--set", "m1=-1"], "parameter 'm1'"),
    (["--set", "mutation_probability=2"], "parameter 'mutation_probability'"),
    (["--set", "bits_sigma=0"], "parameter 'bits_sigma'"),
    (["--set", "dt=0"], "parameter 'dt'"),
    (["--set", "friction_model=glue"], "parameter 'friction_model'"),
    (["--set", "nonsense=1"], "unknown parameter 'nonsense'"),
    (["--case", "case9"], "unknown case 'case9'"),
    (["--set", "novalue"], "NAME=VALUE"),
])
def test_cli_rejects_bad_input_and_writes_nothing(tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    assert main(["sim", "--out", str(out)] + argv) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()


def test_each_node_takes_only_its_rows_and_the_learner_never_the_truth():
    learner, controller = params.load_case("case1", node="learner"), params.load_case("case1", node="controller")
    for hidden in ("mu", "sigma", "friction_model", "stribeck_c1", "position_variation",
                   "noise_x1", "noise_x1dot", "noise_f_n"):
        for p in (learner, controller):
            assert not hasattr(p, hidden), (type(p).__name__, hidden)
    assert params.load_case("case1", node="plant").mu == 0.5
    assert hasattr(controller, "command_timeout")  # node-only rows of its own
    assert not hasattr(params.load_case("case1"), "command_timeout")  # not a row of the run
    with pytest.raises(AttributeError):
        learner.mu_min = 1.0  # frozen


def test_node_keyed_sections_as_rclpy_reads_them(tmp_path):
    f = tmp_path / "keyed.yaml"
    f.write_text("/**:\n  ros__parameters:\n    case: keyed\n    mu: 0.5\n"
                 "plant:\n  ros__parameters:\n    mu: 0.9\n"
                 "/learner:\n  ros__parameters:\n    population: 20\n    generations: 5\n")
    run = params.load_case(str(f))
    assert (run.mu, run.population, run.case) == (0.9, 20, "keyed")  # as the plant reads it
    assert params.load_case(str(f), node="plant").mu == 0.9
    assert params.load_case(str(f), node="learner").population == 20
    assert params.load_case(str(f), node="plant").population == 100  # the plant was not given it
    g = tmp_path / "bad.yaml"
    g.write_text("plant:\n  ros__parameters:\n    learner: rls\n")
    with pytest.raises(params.ParameterError, match="the plant does not take it"):
        params.load_case(str(g))
    h = tmp_path / "clash.yaml"
    h.write_text("plant:\n  ros__parameters:\n    dt: 0.001\n"
                 "learner:\n  ros__parameters:\n    dt: 0.002\n")
    with pytest.raises(params.ParameterError, match="'dt' is 0.001 for the plant but 0.002"):
        params.load_case(str(h))


def test_ints_are_accepted_where_floats_are_meant():
    assert params.validate({"mu": 1}).mu == 1.0 and isinstance(params.validate({"mu": 1}).mu, float)


@pytest.mark.parametrize("values,words", [
    ({"population": 100000, "generations": 100000}, "population x generations = 10,000,000,000"),
    ({"duration": 3600.0, "dt": 1e-6}, "duration / dt = 3,600,000,000"),
])
def test_combinations_that_would_not_fit_are_refused_by_name(values, words):
    with pytest.raises(params.ParameterError, match=words):
        params.validate(values)


def test_names_become_paths_and_markdown_only_sanitised():
    assert params.safe_name("../../etc") == "_.._etc" and "/" not in params.safe_name("a/b")
    assert params.safe_name("case1") == "case1" and params.safe_name("") == "_"
    assert params.safe_name("x` | <b>") == "x_____b_"


def test_a_renamed_row_is_refused_naming_its_new_name_and_left_out_of_an_older_bag():
    """idle_timeout (the recorder's give-up) is command_timeout now: given, it is refused
    with the new name; recorded in an older bag's parameters, the report leaves it out."""
    with pytest.raises(params.ParameterError, match=r"'idle_timeout' \(did you mean "
                                                    r"command_timeout \(its new name\)\?\)"):
        params.validate({"idle_timeout": 5.0})
    import json
    from frictionga_ros.analysis.report import _run_parameters
    from frictionga_ros.topics import COUNTED
    names = {t.name: t.name for t in COUNTED}
    old = dict(params.validate({}).as_dict(), idle_timeout=5.0)
    p = _run_parameters("bag", {"frictionga.params": json.dumps(old)}, set(names.values()), names)
    assert p.mu == old["mu"] and "idle_timeout" not in p.as_dict()


def test_bad_input_has_one_base_and_a_bag_or_store_error_is_not_a_parameter_error():
    """InputError is what every command turns into one line and exit 2; a bad bag or a sweep
    store is not a bad parameter."""
    from frictionga_ros.analysis.store import StoreError
    from frictionga_ros.bagfile import BagError
    for error in (params.ParameterError, BagError, StoreError):
        assert issubclass(error, params.InputError)
    assert not issubclass(BagError, params.ParameterError)
    assert not issubclass(StoreError, params.ParameterError)
