# One image for every lab role of the distributed emulator (docker-compose.yml, deploy/README.md).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
COPY . .
RUN pip install . && mkdir -p /opt/hybridlab && cp deploy/config.json /opt/hybridlab/config.json && rm -rf /src

# Fill numba's cache (in site-packages) with the compose run's equations and the monolithic solver now,
# so that a fresh container loads them instead of compiling before its first step.
RUN hybridlab compile --config /opt/hybridlab/config.json

WORKDIR /data
ENTRYPOINT ["hybridlab"]
CMD ["--help"]
