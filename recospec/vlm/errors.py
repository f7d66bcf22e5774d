"""The errors of the VLM client: every way a model server can fail, as one of ours.

All are :class:`~recospec.errors.RecoError` subclasses, so a caller that catches ``RecoError``
never sees a raw ``urllib``/``socket``/``json`` exception. :class:`VLMDetector
<recospec.vlm.detector.VLMDetector>` catches :class:`VLMError` and reports no descriptor: a model
that is down, slow or broken never stops the control loop.
"""

from __future__ import annotations

from recospec.errors import RecoError


class VLMError(RecoError):
    """A chat-completions request that gave no usable reply."""

    #: whether trying the same request again may help (a 503 may; a 401 will not)
    retryable: bool = False
    #: how many HTTP tries the client made before giving up (set by the client)
    tries: int = 1


class VLMConnectionError(VLMError):
    """The server could not be reached: refused, reset, unknown host, TLS failure."""

    retryable = True


class VLMTimeoutError(VLMError):
    """The server took longer than the client's timeout to connect or to answer."""

    retryable = True


class VLMHTTPError(VLMError):
    """The server answered with an HTTP error status; carries the status and a body excerpt."""

    def __init__(self, status: int, body: str, url: str):
        self.status = int(status)
        self.body = body
        self.url = url
        # 408 request timeout, 409 conflict, 429 rate limit, 5xx server trouble: worth a retry
        self.retryable = self.status in (408, 409, 429) or self.status >= 500
        super().__init__(f"expected HTTP 200 from {url}, found HTTP {self.status}: {body or '(empty body)'}")


class VLMRedirectError(VLMError):
    """The server answered with a redirect. It is never followed: a redirect would carry the
    request, API key included, to a host nobody configured. Not retried."""

    def __init__(self, status: int, location: str, url: str):
        self.status = int(status)
        self.location = location
        self.url = url
        super().__init__(f"expected an answer from {url}, found HTTP {self.status}: a redirect to "
                         f"{location}, which recospec does not follow (point the base URL at "
                         "the server itself)")


class VLMResponseError(VLMError):
    """A 200 reply whose body is not a chat completion (not JSON, no choices, no content)."""
