# The real rig: the driver talks to the Arduino over USB serial; host networking so that DDS
# reaches the other machines of the lab. Build the image first (see docker/README.md).
#
#   docker compose -f docker/compose.rig.yaml up
services:
  rig:
    image: tdcr:jazzy
    build:
      context: ..
      dockerfile: docker/Dockerfile
    network_mode: host
    ipc: host
    devices:
      - /dev/ttyACM0:/dev/ttyACM0
    environment:
      - ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}
    volumes:
      - ./runs:/runs
    command: ["ros2", "launch", "tdcr_softening", "rig.launch.py", "port:=/dev/ttyACM0",
              "rviz:=false"]
