# One image for every lab role of the distributed emulator (see docker-compose.yml and deploy/README.md).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /src
COPY . .
RUN pip install . && rm -rf /src

WORKDIR /work
ENTRYPOINT ["hybridlab"]
CMD ["--help"]
