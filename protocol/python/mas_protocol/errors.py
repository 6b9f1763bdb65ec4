"""The one shape of every decoder's refusal: a `reason` to count rejections by (RejectCounter)
and a `detail` for the log. Each wire format subclasses it under its own name."""
from __future__ import annotations


class RejectedInput(ValueError):
    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail
