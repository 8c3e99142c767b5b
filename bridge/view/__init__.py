"""See what the robot sees: the bus drawn in the Rerun viewer (docs/VIEW.md).

``scene`` turns the typed messages of bridge.protocol into Rerun entities (no Zenoh there),
``node`` is the subscribe-only node that feeds it, ``server`` runs Rerun's web viewer on an address
of our choosing, and ``attach`` wires all three for the ``--view``/``--save`` flags of the verbs.
"""
