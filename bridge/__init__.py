"""bridge: the only package that imports Zenoh and the four component libraries.

It wraps each library (dialogue, nlu, vision, gwr) in a node, wires the nodes over the
contracts of docs/PROTOCOL.md, records and replays sessions, and holds the CLI.
"""
