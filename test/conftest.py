import pytest

from frictionga_ros import params as P


@pytest.fixture
def case1():
    return P.load_case("case1")


def case(name="case1", **over):
    return P.load_case(name, over)
