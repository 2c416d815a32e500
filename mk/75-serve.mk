# `make serve`: one simulated robot (the SIL firmware + the plant in C, real time) behind socketcand on
# 127.0.0.1:29536 until Ctrl-C; `pcwtool ... -i socketcand`, cantools monitor, python -m can.viewer
# and scripts join it (host_sim/pcwsim/serve.py). SERVE_ARGS passes options: make serve
# SERVE_ARGS="--port 0 -E mu=0.2".

SERVE_ARGS ?=

.PHONY: serve
serve: deps venv $(BUILD)/host/libpcw_sil.so $(BUILD)/host/libpcw_plant.so
	@echo "==> make serve: pcwsim serve $(SERVE_ARGS) (Ctrl-C stops it)"
	@$(VENV)/bin/pcwsim serve $(SERVE_ARGS)
