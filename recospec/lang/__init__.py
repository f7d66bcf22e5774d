"""The `.reco` language: sources, the Lark parser, lowering to the typed IR, checks, formatting.

The bottom of the pipeline: nothing here imports the descriptor, the engine, the compiler or
anything above them (docs/architecture.md).
"""
