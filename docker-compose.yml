# The distributed emulator as containers: one zenoh router and one container per lab role of HS1, every
# role a zenoh client of the router. The run is deploy/config.json (mounted read-only at
# /config/config.json).
#
# The router authenticates every client (user and password) and lets only the lab's services publish on
# hybridlab/** (deploy/zenohd.json5). Make the secrets it and the services read once, then start:
#
#   sh deploy/make-secrets.sh
#   docker compose up --build --abort-on-container-exit
#
# The coordinator prints "run compose-HS1: N steps, wall ... s" when every role is done; the recorder
# writes the run to ./runs/compose-HS1.mcap (open it with `hybridlab replay`, `hybridlab view` or Foxglove).
#
# Every service is the zenoh user of its own name; its password is the Docker secret <service>_password,
# mounted at /run/secrets/zenoh_password and read through HYBRIDLAB_ZENOH_PASSWORD_FILE.

x-role: &role
  build: .
  depends_on:
    - router
  volumes:
    # config.json alone: deploy/secrets/ must stay out of the containers
    - ./deploy/config.json:/config/config.json:ro

services:
  router:
    # zenohd; the config's major.minor is that of the Python eclipse-zenoh (tests/test_deploy.py)
    image: eclipse/zenoh:1.10.1
    # the image's entrypoint is zenohd; the config listens on tcp/0.0.0.0:7447
    command: ["-c", "/etc/zenoh/zenohd.json5"]
    volumes:
      - ./deploy/zenohd.json5:/etc/zenoh/zenohd.json5:ro
    secrets:
      - zenoh_users
    expose:
      - "7447"

  coordinator:
    <<: *role
    command: ["node", "coordinator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447", "--with-recorder"]
    environment:
      HYBRIDLAB_CONNECT_TIMEOUT: "30"  # s: a service may start before the router
      HYBRIDLAB_ZENOH_USER: coordinator
      HYBRIDLAB_ZENOH_PASSWORD_FILE: /run/secrets/zenoh_password
    secrets:
      - source: coordinator_password
        target: zenoh_password

  computational:
    <<: *role
    command: ["node", "computational", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
    environment:
      HYBRIDLAB_CONNECT_TIMEOUT: "30"  # s: a service may start before the router
      HYBRIDLAB_ZENOH_USER: computational
      HYBRIDLAB_ZENOH_PASSWORD_FILE: /run/secrets/zenoh_password
    secrets:
      - source: computational_password
        target: zenoh_password

  actuator:
    <<: *role
    command: ["node", "actuator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
    environment:
      HYBRIDLAB_CONNECT_TIMEOUT: "30"  # s: a service may start before the router
      HYBRIDLAB_ZENOH_USER: actuator
      HYBRIDLAB_ZENOH_PASSWORD_FILE: /run/secrets/zenoh_password
    secrets:
      - source: actuator_password
        target: zenoh_password

  physical:
    <<: *role
    command: ["node", "physical", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
    environment:
      HYBRIDLAB_CONNECT_TIMEOUT: "30"  # s: a service may start before the router
      HYBRIDLAB_ZENOH_USER: physical
      HYBRIDLAB_ZENOH_PASSWORD_FILE: /run/secrets/zenoh_password
    secrets:
      - source: physical_password
        target: zenoh_password

  recorder:
    <<: *role
    command: ["record", "--run-id", "compose-HS1", "--out", "/runs/compose-HS1.mcap", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
    volumes:
      - ./deploy/config.json:/config/config.json:ro
      - ./runs:/runs
    environment:
      HYBRIDLAB_CONNECT_TIMEOUT: "30"  # s: a service may start before the router
      HYBRIDLAB_ZENOH_USER: recorder
      HYBRIDLAB_ZENOH_PASSWORD_FILE: /run/secrets/zenoh_password
    secrets:
      - source: recorder_password
        target: zenoh_password

# made by deploy/make-secrets.sh; deploy/secrets/ is in .gitignore and .dockerignore
secrets:
  zenoh_users:
    file: ./deploy/secrets/zenoh_users
  coordinator_password:
    file: ./deploy/secrets/coordinator.password
  computational_password:
    file: ./deploy/secrets/computational.password
  actuator_password:
    file: ./deploy/secrets/actuator.password
  physical_password:
    file: ./deploy/secrets/physical.password
  recorder_password:
    file: ./deploy/secrets/recorder.password
