"""Schemathesis hooks for alight's API fuzz run (loaded by tests/api-fuzz/run.sh).

`GET /api/video.mjpeg` answers `multipart/x-mixed-replace`: one JPEG part after another for as
long as the client stays. Schemathesis 4.32 reads a `text/event-stream` body only until the
request timeout, but reads any other body to its end, which this one never reaches; and the
per-read timeout never fires, since a frame arrives every 100 ms. So the fuzzer would hang on
the first video request.

This hook reads such a body the way a viewer that looks at one frame and leaves does: up to the
end of its first part, then closes the connection. Schemathesis checks the status, headers and
content type as sent, and gets the first part as the body (marked as cut short). A stream that
sends nothing within the request timeout still fails as a timeout. Nothing is skipped: the
hook only bounds how much of an endless body is read.

`GET /api/live` is a WebSocket. A schema-valid request carries the handshake headers, so the
service answers 101 Switching Protocols and starts sending WebSocket frames. `requests` does not
speak WebSocket and would put the connection back in its pool, where the next request would read
those frames as its answer. This hook hangs up after a 101 instead, as a client that only wanted
to see the handshake succeed.
"""

import email.message

import schemathesis
from schemathesis.core.transport import STREAM_CUT_SHORT_ATTRIBUTE

MIXED_REPLACE = "multipart/x-mixed-replace"
CHUNK = 64 * 1024
# A part's headers end here; the first part is small (a downscaled JPEG), so this is a
# safety net against a server that never ends its first part, not a limit a frame reaches.
MAX_FIRST_PART = 8 * 1024 * 1024


def _boundary(content_type):
    msg = email.message.Message()
    msg["Content-Type"] = content_type
    return msg.get_param("boundary")


def _first_part_end(body, delimiter):
    """The length of `body` up to the end of its first part, or None while it is incomplete."""
    start = body.find(delimiter)
    if start < 0:
        return None
    headers_end = body.find(b"\r\n\r\n", start)
    if headers_end < 0:
        return None
    data_start = headers_end + 4
    for line in body[start:headers_end].split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length" and value.strip().isdigit():
            end = data_start + int(value)
            return end if len(body) >= end else None
    # No length: the part ends where the next delimiter starts.
    next_start = body.find(delimiter, data_start)
    return next_start if next_start >= 0 else None


def _hang_up_after_upgrade(response, **_send_kwargs):
    if response.status_code == 101:
        # A 1xx answer has no body; the connection now belongs to the other protocol.
        response._content = b""
        response._content_consumed = True
        response.raw.close()
    return response


def _read_first_part(response, **_send_kwargs):
    content_type = response.headers.get("Content-Type", "")
    if not content_type.lower().startswith(MIXED_REPLACE):
        return response
    boundary = _boundary(content_type)
    body = bytearray()
    if boundary:
        delimiter = b"--" + boundary.encode()
        while len(body) < MAX_FIRST_PART:
            # Blocks for at most the request timeout (urllib3's read timeout).
            chunk = response.raw.read1(CHUNK)
            if not chunk:
                break
            body += chunk
            end = _first_part_end(body, delimiter)
            if end is not None:
                del body[end:]
                break
    response._content = bytes(body)
    response._content_consumed = True
    setattr(response, STREAM_CUT_SHORT_ATTRIBUTE, True)
    # Ends the stream: the server sees the viewer leave.
    response.raw.close()
    return response


@schemathesis.hook
def before_call(context, case, kwargs):
    hooks = kwargs.setdefault("hooks", {})
    hooks.setdefault("response", []).extend([_hang_up_after_upgrade, _read_first_part])
