#!/usr/bin/env python3
"""Serves web/dist like `python3 -m http.server`, sending a file's `.gz`
twin (written by build.sh) with `Content-Encoding: gzip` to a browser that
accepts gzip: the 8 MB wasm travels as 3 MB. Every response says the page
is cross-origin isolated (COOP + COEP; it loads nothing from elsewhere), so
the browser's `performance.now()` has 5 µs steps rather than 100 µs and the
page's timings (`lfdBenchRefit`, frame CPU times) resolve what they time.

    serve.py DIRECTORY PORT
"""
import http.server
import os
import sys


class Handler(http.server.SimpleHTTPRequestHandler):
    def end_headers(self):
        self.send_header("Cross-Origin-Opener-Policy", "same-origin")
        self.send_header("Cross-Origin-Embedder-Policy", "require-corp")
        super().end_headers()

    def send_head(self):
        path = self.translate_path(self.path)
        gz = path + ".gz"
        accepts = "gzip" in self.headers.get("Accept-Encoding", "")
        if accepts and os.path.isfile(path) and os.path.isfile(gz):
            f = open(gz, "rb")
            self.send_response(200)
            self.send_header("Content-Type", self.guess_type(path))
            self.send_header("Content-Encoding", "gzip")
            self.send_header("Content-Length", str(os.fstat(f.fileno()).st_size))
            self.send_header("Vary", "Accept-Encoding")
            self.end_headers()
            return f
        return super().send_head()


def main():
    directory, port = sys.argv[1], int(sys.argv[2])
    handler = lambda *a, **k: Handler(*a, directory=directory, **k)  # noqa: E731
    http.server.ThreadingHTTPServer(("127.0.0.1", port), handler).serve_forever()


if __name__ == "__main__":
    main()
