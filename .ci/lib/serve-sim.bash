# Sourced by scripts that need a running `odolab serve-sim` on a free loopback port.
# start_serve_sim BIN LOG [serve-sim flags…]: starts it in the background and sets
# `serve_sim_pid` and `serve_sim_endpoint` (tcp://127.0.0.1:PORT); fails, showing its log, if it
# does not say where it serves within 10 s.
start_serve_sim() {
    local bin="$1" log="$2"
    shift 2
    # Emptied here, not by the background job's redirection, which may come after the first
    # look below and leave a previous server's endpoint to be read.
    : >"$log"
    "$bin" serve-sim --bind 'tcp://127.0.0.1:*' "$@" >"$log" 2>&1 &
    serve_sim_pid=$!
    serve_sim_endpoint=""
    for _ in $(seq 100); do
        serve_sim_endpoint=$(sed -n 's/^odolab serve-sim: serving on //p' "$log")
        [ -n "$serve_sim_endpoint" ] && return 0
        sleep 0.1
    done
    echo "FAIL: odolab serve-sim did not start:" >&2
    cat "$log" >&2
    return 1
}
