# Sourced by the start scripts: start node processes in the background and stop
# every one of them, whatever ends the script.
#
#   pids+=("$!")         after starting each process in the background
#   stop_processes       SIGTERM to all, up to 5 s for them to exit, then SIGKILL
#
# SIGTERM, not SIGINT: background jobs of a non-interactive shell start with SIGINT
# ignored (rclpy re-arms it, but nothing here has to rely on that). The recorder
# needs up to 4 s after SIGTERM to drain and close its file, hence the 5 s.
pids=()

stop_processes() {
  local pid alive
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 50); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
