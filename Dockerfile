# Mirrors the README's install steps (`make install`, `make run`); it cannot be built on the
# development machine (no Docker engine there).
#   docker build -t uuv . && docker run -p 8000:8000 -p 8080:8080 -e UUV_API_TOKEN=<at least 12 characters> uuv
# The server binds every interface of the container, so it refuses to start without the token
# (UUV_API_TOKEN; every /api and /ws request then carries it). The 3D scene binds there too and
# admits only a browser that gave the token: open http://<host>:8000/scene?token=<token> once (the
# token is kept in a cookie; the same host port must map to 8080, as above).
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends make git gcc libc6-dev && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY . .
RUN make install PYTHON=python3.11
EXPOSE 8000 8080
# The server itself is the container's first process, so that `docker stop` (SIGTERM) reaches it: its
# running jobs then end interrupted within 20 s (docs/reliability.md; use `docker stop -t 30`, Docker's
# default 10 s may cut a slow stop short, which a restart then also marks interrupted).
CMD [".venv/bin/uuv", "serve", "--host", "0.0.0.0"]
