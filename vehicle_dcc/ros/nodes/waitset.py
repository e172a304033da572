"""A wait-set loop for one node, for a node whose data path sets the pace (a corner controller; the
logger, which wakes once per step on /plant/state and empties every reader).

rclpy's executors wake once per ready entity and hand every message to a callback; the node then
cannot say which reader it is waiting for, nor take what else is ready on the same wake-up.
:class:`WaitSetLoop` gives that choice back: :meth:`WaitSetLoop.wait` blocks on the subscriptions
the node names (the one whose sample completes its next step), and the node then takes what it
wants from any reader itself (``Subscription.handle.take_message``), ready or not.

Everything else of the node keeps working as under an executor:

- its timers (``create_timer``), on every wait: rcl computes the wait's timeout from them, so they
  fire on time whatever the traffic;
- its services (the parameter services: ``ros2 param set``, ``set_parameters``), at most every
  :data:`SERVICES_S`, answered between two control steps: a request waits up to that much longer
  than under an executor. Each service in a wait set costs rmw_wait its attach and detach on every
  wait; the corner's six parameter services were about 10 µs of its Python thread's 70-110 µs a
  step (bench/bench_corner.py, same-minute pairs), on the path every step waits for;
- its waitables (the QoS event handlers rclpy gives every publisher and subscription: warnings of
  an incompatible QoS or type), at most every :data:`HOUSEKEEPING_S`: a warning may come that much
  later, and the control path's wake-ups do not pay for a dozen event handles each;
- shutdown: the context's shutdown (SIGTERM through ``run_node``) wakes the wait through a guard
  condition and sets :attr:`WaitSetLoop.stopped`; Ctrl-C (SIGINT), which rclpy's own handler turns
  into its SIGINT guard condition, raises KeyboardInterrupt out of :meth:`WaitSetLoop.wait`, as an
  executor's spin does.

Subscriptions the node does not name are never waited on; their samples stay in the reader's history
(KEEP_LAST) until the node takes them. A node that subscribes to more topics after the loop was made
(the recorder's discovery) gets a larger wait set on the next wait that names more readers than it
holds. Clients are not served: a node with one is refused.
"""
from __future__ import annotations

import time

from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.waitable import NumberOfEntities

# The longest one wait blocks [ns]: a Python signal handler runs only between two waits, so this
# bounds how long a stop asked for by a signal takes (what spin_once's timeout of 0.1 s did before).
MAX_WAIT_NS = 100_000_000
# How often the waitables (QoS event handlers) are waited on too [s].
HOUSEKEEPING_S = 0.5
# How often the services are waited on too [s]: the longest a parameter request waits for its turn.
SERVICES_S = 0.02


class WaitSetLoop:
    """Waits for one node's named subscriptions and serves its timers, services and waitables meanwhile."""

    def __init__(self, node: Node) -> None:
        if list(node.clients):
            raise ValueError(f"node {node.get_name()}: a WaitSetLoop serves no clients")
        self.node = node
        self.stopped = False
        context = node.context
        self._wake = GuardCondition(lambda: None, None, context=context)
        self._sigint = SignalHandlerGuardCondition(context)
        context.on_shutdown(self._on_shutdown)
        self._timers = list(node.timers)
        self._services = list(node.services)
        self._waitables = list(node.waitables)
        self._build_wait_set(len(list(node.subscriptions)))
        self._next_housekeeping = 0.0
        self._next_services = 0.0
        if not context.ok():
            self.stopped = True

    def _build_wait_set(self, subscriptions: int) -> None:
        extra = NumberOfEntities()
        for waitable in self._waitables:
            extra += waitable.get_num_entities()
        self._subscription_capacity = subscriptions
        self._wait_set = _rclpy.WaitSet(
            subscriptions + extra.num_subscriptions, 2 + extra.num_guard_conditions,
            len(self._timers) + extra.num_timers, extra.num_clients, len(self._services) + extra.num_services,
            extra.num_events, self.node.context.handle)

    def _on_shutdown(self) -> None:
        self.stopped = True
        self._wake.trigger()

    def wait(self, subscriptions, timeout_ns: int = MAX_WAIT_NS) -> list[int]:
        """Block until one of ``subscriptions`` has a sample, a timer is due, a service request came or
        the context shut down, at most ``timeout_ns``; run the due timers and answer the requests.

        Returns the ``handle.pointer`` of each of ``subscriptions`` with a sample (the caller takes it).
        """
        if len(subscriptions) > self._subscription_capacity:  # the node subscribed to more since
            self._build_wait_set(len(list(self.node.subscriptions)))
        ws = self._wait_set
        ws.clear_entities()
        for sub in subscriptions:
            ws.add_subscription(sub.handle)
        ws.add_guard_condition(self._wake.handle)
        ws.add_guard_condition(self._sigint.handle)
        for timer in self._timers:
            ws.add_timer(timer.handle)
        now = time.monotonic()
        serve = bool(self._services) and now >= self._next_services
        if serve:
            self._next_services = now + SERVICES_S
            for service in self._services:
                ws.add_service(service.handle)
        elif self._services:  # a request that came meanwhile waits at most until the next turn
            timeout_ns = min(timeout_ns, max(0, int((self._next_services - now) * 1e9)))
        housekeeping = False
        if self._waitables:
            if now >= self._next_housekeeping:
                housekeeping = True
                self._next_housekeeping = now + HOUSEKEEPING_S
                for waitable in self._waitables:
                    waitable.add_to_wait_set(ws)
        ws.wait(min(timeout_ns, MAX_WAIT_NS))
        if self.stopped:
            return []
        if self._sigint.handle.pointer in ws.get_ready_entities("guard_condition"):
            raise KeyboardInterrupt
        if self._timers:
            due = ws.get_ready_entities("timer")
            if due:
                for timer in self._timers:
                    # is_timer_ready: rcl reports a cancelled timer as ready (rclpy's executor checks too)
                    if timer.handle.pointer in due and timer.handle.is_timer_ready():
                        timer.handle.call_timer()
                        timer.callback()
        if serve:
            asked = ws.get_ready_entities("service")
            if asked:
                for service in self._services:
                    if service.handle.pointer in asked:
                        self._answer(service)
        if housekeeping:
            for waitable in self._waitables:
                if waitable.is_ready(ws):
                    _run(waitable.execute(waitable.take_data()))
        return ws.get_ready_entities("subscription") if subscriptions else []

    @staticmethod
    def _answer(service) -> None:
        request, header = service.handle.service_take_request(service.srv_type.Request)
        if header is None:
            return
        service.send_response(service.callback(request, service.srv_type.Response()), header)


def _run(coroutine) -> None:
    """Run a waitable's ``execute`` coroutine: the event handlers' call their callback and never await."""
    try:
        coroutine.send(None)
    except StopIteration:
        return
    coroutine.close()  # it awaited something no executor here would ever complete
