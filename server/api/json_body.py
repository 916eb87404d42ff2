"""Routes whose JSON bodies are decoded by msgspec (C, about twice as fast as the
standard library on a robot's 3000-point cloud), with the same answers.

FastAPI decodes a JSON body with ``Request.json()`` (the standard library's
``json.loads``). :class:`FastJSONRoute` gives its handler a request whose ``json()``
tries msgspec first; whatever msgspec refuses (NaN or Infinity, a number out of range,
a lone surrogate, UTF-16, invalid JSON) is decoded by the standard library as before,
so a body decodes to the same values, or fails with the same 422, as without it.
Used by the prediction routes (``APIRouter(route_class=FastJSONRoute)``).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Coroutine
from typing import Any

import msgspec
from fastapi import Request, Response
from fastapi.routing import APIRoute

_decoder = msgspec.json.Decoder()


class FastJSONRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                self._json = _decoder.decode(body)
            except msgspec.DecodeError:  # the standard library's answer, or its error
                self._json = json.loads(body)
        return self._json


class FastJSONRoute(APIRoute):
    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def fast_json_handler(request: Request) -> Response:
            return await handler(FastJSONRequest(request.scope, request.receive))

        return fast_json_handler
