"""The descriptor reader's limits and its fields, in one place."""

MAX_BYTES = 1_048_576  # 1 MiB: anything larger is refused unread (too_large)
MAX_DEPTH = 32  # arrays/objects nested deeper than this are refused unparsed (invalid_json)
PREVIEW_CHARS = 200  # offending strings are cut to this length in a Reason's value

FIELDS = ("task", "failure", "stage", "entities", "confidence", "reward_mask")
REQUIRED = FIELDS[1:]  # "task" may be left out; the compiler decides whether that is enough
