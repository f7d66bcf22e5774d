"""A VLM recovery descriptor: strict reading, its JSON Schema, and rejection reasons as data."""

from recospec.descriptor.limits import FIELDS, MAX_BYTES
from recospec.descriptor.reading import (
    Descriptor,
    DescriptorRecord,
    read_descriptor,
    read_descriptor_lines,
    read_partial,
)
from recospec.descriptor.rejection import Reason, Rejection

__all__ = ["FIELDS", "MAX_BYTES", "Descriptor", "DescriptorRecord", "Reason", "Rejection",
           "read_descriptor", "read_descriptor_lines", "read_partial"]
