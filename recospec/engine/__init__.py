"""Expression closures: IR expressions bound to entities and evaluated on plain-data states.

The engine knows the IR and states, nothing of descriptors or rewards (docs/architecture.md).
"""
