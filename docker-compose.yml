# The distributed emulator as containers: one zenoh router and one container per lab role of HS1, every
# role a zenoh client of the router. The run is deploy/config.json (mounted read-only at /config).
#
#   docker compose up --build --abort-on-container-exit
#
# The coordinator prints "run compose-HS1: N steps, wall ... s" when every role is done.
# There is no recorder service yet: recording a run (MCAP/Rerun) is a later issue.

x-role: &role
  build: .
  depends_on:
    - router
  volumes:
    - ./deploy:/config:ro

services:
  router:
    image: eclipse/zenoh
    # the image's entrypoint is zenohd
    command: ["-l", "tcp/0.0.0.0:7447"]
    expose:
      - "7447"

  coordinator:
    <<: *role
    command: ["node", "coordinator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  computational:
    <<: *role
    command: ["node", "computational", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  actuator:
    <<: *role
    command: ["node", "actuator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  physical:
    <<: *role
    command: ["node", "physical", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
