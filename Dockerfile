# One image for every lab role of the distributed emulator (docker-compose.yml, deploy/README.md).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
COPY . .
RUN pip install . && rm -rf /src

# Compile the HS1 node equations into numba's cache (in site-packages) now: a fresh container would
# otherwise spend ~30 s compiling before its Hello, against the run's 60 s startup timeout.
RUN python -c "from hybridlab.nodes.config import RunConfig; from hybridlab.nodes.inprocess import run_inprocess; run_inprocess(RunConfig(run_id='warm', system='HS1', duration=0.01))"

WORKDIR /data
ENTRYPOINT ["hybridlab"]
CMD ["--help"]
