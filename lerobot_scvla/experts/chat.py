"""A minimal client of any OpenAI-compatible ``/v1/chat/completions`` endpoint, with an image.

The configuration holds the base URL, the model and the *name* of the environment variable that holds the
API key (:attr:`ChatEndpointConfig.api_key_env`): the key is read from the environment at each request and
is never stored in a config, a log, an exception message or a checkpoint. Requests time out after
``timeout_s``; timeouts, connection errors, HTTP 429 and 5xx are retried ``retries`` times with exponential
back-off; other HTTP errors are not. Failures raise :class:`EndpointError` with a short reason that callers
may log (it never contains headers or the key).
"""

from __future__ import annotations

import base64
import http.client
import json
import logging
import os
import re
import socket
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from typing import Any

logger = logging.getLogger(__name__)

ENV_NAME_RE = re.compile(r"^[A-Z_][A-Z0-9_]*$")
COMPLETIONS_PATH = "/chat/completions"


class EndpointError(RuntimeError):
    """The endpoint gave no usable answer; ``reason`` says why in a few words (safe to log)."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


@dataclass
class ChatEndpointConfig:
    """An OpenAI-compatible chat-completions endpoint.

    Attributes:
        base_url: e.g. ``https://api.openai.com/v1`` or ``http://127.0.0.1:8000/v1`` (``/chat/completions`` is
            appended unless the URL already ends with it); empty = no endpoint.
        model: the model name sent in the request.
        api_key_env: the NAME of the environment variable holding the API key (upper case, e.g.
            ``OPENAI_API_KEY``); unset or empty variable = no ``Authorization`` header (local servers).
        timeout_s: per-request timeout in seconds.
        retries: extra tries after a timeout, a connection error, HTTP 429 or 5xx.
        retry_backoff_s: wait before the first retry, doubled for each next one.
        max_tokens: the answer's token limit.
        temperature: sampling temperature.
    """

    base_url: str = ""
    model: str = "gpt-4o"
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = 30.0
    retries: int = 2
    retry_backoff_s: float = 1.0
    max_tokens: int = 64
    temperature: float = 0.0

    def __post_init__(self) -> None:
        if self.api_key_env and not ENV_NAME_RE.match(self.api_key_env):
            raise ValueError(
                "api_key_env names the environment variable that holds the API key (upper case, e.g. "
                "OPENAI_API_KEY); it must not be the key itself."
            )
        if self.timeout_s <= 0 or self.retries < 0 or self.retry_backoff_s < 0:
            raise ValueError("timeout_s must be > 0, retries and retry_backoff_s >= 0.")

    @property
    def enabled(self) -> bool:
        """Whether an endpoint is configured."""
        return bool(self.base_url.strip())

    @property
    def url(self) -> str:
        """The full chat-completions URL."""
        base = self.base_url.strip().rstrip("/")
        return base if base.endswith(COMPLETIONS_PATH) else base + COMPLETIONS_PATH


def _content_text(message: Any) -> str:
    content = message.get("content") if isinstance(message, dict) else None
    if isinstance(content, str):
        return content
    if isinstance(content, list):  # a list of content parts
        return " ".join(p.get("text", "") for p in content if isinstance(p, dict))
    raise EndpointError("malformed response (no message content)")


class ChatClient:
    """Sends one user message (text + PNG image) and returns the assistant's text.

    Args:
        config: the endpoint.
    """

    def __init__(self, config: ChatEndpointConfig):
        self.config = config

    def _request(self, text: str, image_png: bytes) -> urllib.request.Request:
        cfg = self.config
        image_url = "data:image/png;base64," + base64.b64encode(image_png).decode("ascii")
        body = {
            "model": cfg.model,
            "messages": [
                {
                    "role": "user",
                    "content": [
                        {"type": "text", "text": text},
                        {"type": "image_url", "image_url": {"url": image_url}},
                    ],
                }
            ],
            "max_tokens": cfg.max_tokens,
            "temperature": cfg.temperature,
        }
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(cfg.api_key_env, "") if cfg.api_key_env else ""
        if key:
            headers["Authorization"] = f"Bearer {key}"
        return urllib.request.Request(cfg.url, data=json.dumps(body).encode(), headers=headers, method="POST")

    def complete(self, text: str, image_png: bytes) -> str:
        """The endpoint's answer to ``text`` about the image.

        Raises:
            EndpointError: when no endpoint is configured or every try failed (with the last reason).
        """
        cfg = self.config
        if not cfg.enabled:
            raise EndpointError("no endpoint configured")
        reason = "not tried"
        for attempt in range(cfg.retries + 1):
            if attempt:
                time.sleep(cfg.retry_backoff_s * 2 ** (attempt - 1))
            try:
                with urllib.request.urlopen(self._request(text, image_png), timeout=cfg.timeout_s) as resp:
                    payload = json.loads(resp.read().decode("utf-8"))
                return _content_text(payload["choices"][0]["message"])
            except urllib.error.HTTPError as exc:
                reason = f"HTTP {exc.code}"
                if exc.code != 429 and exc.code < 500:
                    break
            except TimeoutError:
                reason = f"timeout after {cfg.timeout_s:g} s"
            except urllib.error.URLError as exc:
                timed_out = isinstance(exc.reason, (TimeoutError, socket.timeout))
                reason = f"timeout after {cfg.timeout_s:g} s" if timed_out else "connection failed"
            except (OSError, http.client.HTTPException):
                reason = "connection failed"
            except (KeyError, IndexError, TypeError, ValueError):
                reason = "malformed response"
                break
            except EndpointError as exc:
                reason = exc.reason
                break
            logger.debug("chat endpoint try %d/%d failed: %s", attempt + 1, cfg.retries + 1, reason)
        tries = attempt + 1
        raise EndpointError(f"{reason} ({tries} {'try' if tries == 1 else 'tries'})")
