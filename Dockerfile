# Mirrors the README's install steps (`make install`, `make run`); it cannot be built on the
# development machine (no Docker engine there).
FROM python:3.11-slim
RUN apt-get update && apt-get install -y --no-install-recommends make git gcc libc6-dev && rm -rf /var/lib/apt/lists/*
WORKDIR /app
COPY . .
RUN make install PYTHON=python3.11
EXPOSE 8000 8080
CMD ["make", "run", "PYTHON=python3.11"]
