"""Container health probe: exit 0 when an HTTP health route answers 200, else 1.

    ltdsim-healthcheck                         # the service: LTDSIM_HOST/LTDSIM_PORT/api/v1/health
    ltdsim-healthcheck http://127.0.0.1:8787/health   # a Dask scheduler or worker

Standard library only, so the image needs no curl.
"""

from __future__ import annotations

import os
import sys
import urllib.request

# A wildcard bind address is not a destination; probe the loopback interface instead.
WILDCARDS = {"", "0.0.0.0", "::", "[::]"}


def service_url() -> str:
    """The service's health route from the same settings `ltdsim serve` reads."""
    host = os.environ.get("LTDSIM_HOST", "127.0.0.1")
    host = "127.0.0.1" if host in WILDCARDS else host
    port = os.environ.get("LTDSIM_PORT", "8000")
    return f"http://{host}:{port}/api/v1/health"


def main(argv: list[str]) -> int:
    url = argv[1] if len(argv) > 1 else service_url()
    try:
        with urllib.request.urlopen(url, timeout=4) as response:
            return 0 if response.status == 200 else 1
    except OSError as exc:
        print(f"unhealthy: {url}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
