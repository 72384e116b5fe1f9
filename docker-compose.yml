# The distributed emulator as containers: one zenoh router and one container per lab role of HS1, every
# role a zenoh client of the router. The run is deploy/config.json (mounted read-only at /config).
#
#   docker compose up --build --abort-on-container-exit
#
# The coordinator prints "run compose-HS1: N steps, wall ... s" when every role is done; the recorder
# writes the run to ./runs/compose-HS1.mcap (open it with `hybridlab replay`, `hybridlab view` or Foxglove).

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
    command: ["node", "coordinator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447", "--with-recorder"]

  computational:
    <<: *role
    command: ["node", "computational", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  actuator:
    <<: *role
    command: ["node", "actuator", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  physical:
    <<: *role
    command: ["node", "physical", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]

  recorder:
    <<: *role
    command: ["record", "--run-id", "compose-HS1", "--out", "/runs/compose-HS1.mcap", "--config", "/config/config.json", "--mode", "client", "--connect", "tcp/router:7447"]
    volumes:
      - ./deploy:/config:ro
      - ./runs:/runs
