"""Graph runs that several test modules of test/ros check, each run once per session."""
import pytest
from graph_checks import rough_road

RECORDED_S = 1.0  # rough_road: every wheel moves from step 0


@pytest.fixture(scope="session")
def recorded_dcc(tmp_path_factory):
    """One recorded DCC run on the node graph, as `simulate --record` records it: (bag, run folder, result,
    scenario). test_ros_graph compares it with the engine and replays it; test_foxglove_layout reads its bag."""
    from vehicle_dcc.params import load_config
    from vehicle_dcc.ros.orchestrate import run_ros

    tmp = tmp_path_factory.mktemp("recorded_dcc")
    scenario = rough_road(RECORDED_S)
    live = run_ros(load_config(), scenario, "dcc", record=tmp / "bag", run_dir=tmp / "run")
    return tmp / "bag", tmp / "run", live, scenario
