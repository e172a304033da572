"""vehicle_dcc: decentralized compliance control of multi-axle heavy-truck suspension on ROS 2.

The public API is what a script needs to run the comparison (README, "Scripting")::

    from vehicle_dcc import load_config, load_scenario, run_inproc, run_ros

``run_inproc`` steps plant and controllers in one Python loop; ``run_ros`` starts the same run as a
ROS 2 node graph, one process per node, and gives the same numbers. Both are loaded on first use
(PEP 562), so ``import vehicle_dcc`` stays light and imports no rclpy.

The package is layered; imports only run downward (docs/architecture.md, test/test_architecture.py):

- the shared kernel at the root: ``errors``, ``params`` (the one validating loader), ``signals``
  (the samples that cross between parts), ``corners`` (corner ids and geometry), ``topics`` (names);
- ``control`` (the laws), ``model`` (truck, road, scenarios), ``bus`` (CAN, SecOC, impairment);
- ``sim`` (the in-process engine and metrics), ``recording`` (bags), ``reliability`` (faults),
  ``report`` (figures);
- ``ros`` (nodes and orchestration: the only place rclpy is imported), then ``commands`` and ``cli``.
"""
from __future__ import annotations

__version__ = "0.2.0"  # 0.2.0: the subpackage layout (docs/architecture.md); keep in step with ros/vehicle_dcc/setup.py and package.xml

# name -> (module, attribute): the facade's lazy exports.
_EXPORTS = {
    "load_config": ("vehicle_dcc.params", "load_config"),
    "load_scenario": ("vehicle_dcc.model.scenarios", "load_scenario"),
    "run_inproc": ("vehicle_dcc.sim.engine", "run_inproc"),
    "run_ros": ("vehicle_dcc.ros.orchestrate", "run_ros"),
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str):
    """Import an export's module on first use: run_ros pulls in rclpy, which a plain import must not."""
    try:
        module, attribute = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'vehicle_dcc' has no attribute {name!r}") from None
    import importlib  # noqa: PLC0415

    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
