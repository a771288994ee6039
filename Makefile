# Front door. `make demo` sets everything up and runs the main job; `make test` runs the tests.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
BUILD := fmus/build
FMUS := actuator valve line chamber cylinder robot2dof

CC ?= cc
# -ftree-vectorize: the solver's vector updates in SIMD (GCC's -O2 leaves most loops scalar); bit-identical results,
# 21 % fewer instructions for the actuator FMU (cosim/bench.py)
CFLAGS := -std=c99 -O2 -ftree-vectorize -fPIC -Wall -Wextra -Werror -fvisibility=hidden
MODEL_SOURCES := $(wildcard models/*.c)
MODEL_HEADERS := $(wildcard models/*.h) $(wildcard fmus/fmi/*.h)
VALVE_TABLE_MAX := $(shell awk '/^.define VALVE_TABLE_MAX / {print $$3}' models/valve.h)
# The FMI-version-free core every FMU is built from; the API shim fmus/fmi/fmi<version>_api.c is added per version.
CORE_SOURCES := fmus/fmi/instance.c fmus/fmi/values.c fmus/fmi/fmustate.c fmus/fmi/solver.c
FMU_INPUTS = $(CORE_SOURCES) fmus/fmi/modeldescription.c $(MODEL_SOURCES) $(MODEL_HEADERS) $(BUILD)/valve_tables.h
TEST_FMUS := stepper

.PHONY: all setup browser fmus test-fmus test bench demo refs study clean crosscheck
.DELETE_ON_ERROR:

all: fmus

setup: $(VENV)/.installed

# Headless Chromium for the study-report tests (Debian's package; CI runs as root on Debian). Installed only when
# missing; CHROMIUM=/path overrides.
browser:
	@command -v $${CHROMIUM:-chromium} >/dev/null 2>&1 || \
	  (DEBIAN_FRONTEND=noninteractive apt-get -qq update && DEBIAN_FRONTEND=noninteractive apt-get -qq install -y chromium >/dev/null)

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $@

fmus: $(FMUS:%=$(BUILD)/%.fmu) $(FMUS:%=$(BUILD)/fmi3/%.fmu) $(BUILD)/libpneumatic.so $(BUILD)/layout.json \
	$(BUILD)/libcontrollers.so $(BUILD)/librobot2dof.so $(BUILD)/fmu_host hardware

# Models that exist only for the tests (tests/fmus/): built beside, never shipped.
test-fmus: $(TEST_FMUS:%=$(BUILD)/tests/%.fmu) $(TEST_FMUS:%=$(BUILD)/tests/fmi3/%.fmu)

$(BUILD)/valve_tables.h: $(wildcard models/valves/*.csv) fmus/fmi/valve_tables.awk
	@mkdir -p $(BUILD)
	awk -v max=$(VALVE_TABLE_MAX) -f fmus/fmi/valve_tables.awk $(wildcard models/valves/*.csv) > $@

# A plant contract (fmus/contracts/<plant>.csv) as the X-macro list of its interface variables.
$(BUILD)/contract_%.h: fmus/contracts/%.csv fmus/fmi/contract_header.awk
	@mkdir -p $(BUILD)
	awk -f fmus/fmi/contract_header.awk $< > $@
$(FMUS:%=$(BUILD)/%.fmu): $(BUILD)/%.fmu: $(BUILD)/contract_%.h
$(FMUS:%=$(BUILD)/fmi3/%.fmu): $(BUILD)/fmi3/%.fmu: $(BUILD)/contract_%.h

# One FMU: $(call fmu,<FMI version 2|3>,<model folder>,<output folder>[,<model identifier>]). The model description
# is generated from the same config.h the binary is compiled from; the .fmu is zipped from the output folder.
# The binary's folder is the platform's name in that FMI version; its name is the model identifier (default: the
# model folder's name).
fmu_platform = $(if $(filter 3,$(1)),x86_64-linux,linux64)
define fmu
	@rm -rf $(3) && mkdir -p $(3)/binaries/$(call fmu_platform,$(1))
	$(CC) $(CFLAGS) -I $(2) -I fmus/fmi -I models -I $(BUILD) fmus/fmi/modeldescription.c -o $(3)/modeldescription -lm
	$(3)/modeldescription $(1) > $(3)/modelDescription.xml && rm $(3)/modeldescription
	$(CC) $(CFLAGS) -I $(2) -I fmus/fmi -I models -I $(BUILD) -shared -Wl,-z,defs $(2)/model.c $(CORE_SOURCES) \
		fmus/fmi/fmi$(1)_api.c $(MODEL_SOURCES) -o $(3)/binaries/$(call fmu_platform,$(1))/$(or $(4),$(notdir $(2))).so -lm
	$(if $(wildcard $(2)/crosscheck_ref.opt),$(call crosscheck_files,$(2),$(3)))
	cd $(3) && rm -f $(abspath $@).part && zip -q -r $(abspath $@).part modelDescription.xml binaries \
		$(if $(wildcard $(2)/crosscheck_ref.opt),documentation) && mv $(abspath $@).part $(abspath $@)
endef

# The FMI cross-check files of a model with fmus/<name>/crosscheck_in.csv (inputs) and crosscheck_ref.opt (the
# settings an importer uses): <name>_in.csv, <name>_ref.opt and <name>_ref.csv, the reference result, simulated
# here by the C host at REF_TOLERANCE (100 times tighter than the RelTol of the .opt), into the FMU's
# documentation/ and beside the .fmu. $(call crosscheck_files,<model folder>,<output folder>)
REF_TOLERANCE := 1e-9
ref_opt = $$(awk -F, '$$1 == "$(2)" {print $$2}' $(1)/crosscheck_ref.opt)
define crosscheck_files
	@mkdir -p $(2)/documentation
	awk -F, '$$1 == "StartTime" && $$2 + 0 != 0 {print FILENAME ": StartTime must be 0"; exit 1}' $(1)/crosscheck_ref.opt
	cp $(1)/crosscheck_in.csv $(2)/documentation/$(notdir $(1))_in.csv
	cp $(1)/crosscheck_ref.opt $(2)/documentation/$(notdir $(1))_ref.opt
	$(BUILD)/fmu_host $(2) --in $(1)/crosscheck_in.csv --out $(2)/documentation/$(notdir $(1))_ref.csv \
		--stop $(call ref_opt,$(1),StopTime) --step $(call ref_opt,$(1),StepSize) --tolerance $(REF_TOLERANCE)
	cp $(2)/documentation/$(notdir $(1))_in.csv $(2)/documentation/$(notdir $(1))_ref.* $(dir $@)
endef
CROSSCHECK_FMUS := $(foreach m,$(FMUS),$(if $(wildcard fmus/$(m)/crosscheck_ref.opt),$(m)))
$(CROSSCHECK_FMUS:%=$(BUILD)/%.fmu): $(BUILD)/%.fmu: fmus/%/crosscheck_in.csv fmus/%/crosscheck_ref.opt $(BUILD)/fmu_host
$(CROSSCHECK_FMUS:%=$(BUILD)/fmi3/%.fmu): $(BUILD)/fmi3/%.fmu: fmus/%/crosscheck_in.csv fmus/%/crosscheck_ref.opt \
	$(BUILD)/fmu_host

$(BUILD)/%.fmu: fmus/%/config.h fmus/%/model.c fmus/fmi/fmi2_api.c $(FMU_INPUTS)
	$(call fmu,2,fmus/$*,$(BUILD)/$*)

$(BUILD)/fmi3/%.fmu: fmus/%/config.h fmus/%/model.c fmus/fmi/fmi3_api.c $(FMU_INPUTS)
	$(call fmu,3,fmus/$*,$(BUILD)/fmi3/$*)

$(BUILD)/tests/%.fmu: tests/fmus/%/config.h tests/fmus/%/model.c fmus/fmi/fmi2_api.c $(FMU_INPUTS)
	$(call fmu,2,tests/fmus/$*,$(BUILD)/tests/$*)

$(BUILD)/tests/fmi3/%.fmu: tests/fmus/%/config.h tests/fmus/%/model.c fmus/fmi/fmi3_api.c $(FMU_INPUTS)
	$(call fmu,3,tests/fmus/$*,$(BUILD)/tests/fmi3/$*)

# The component physics as a plain shared library, for the Python controllers' models (ctypes).
$(BUILD)/libpneumatic.so: $(MODEL_SOURCES) $(MODEL_HEADERS)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -I models -shared -Wl,-z,defs $(MODEL_SOURCES) -o $@ -lm -fvisibility=default

# The force controllers' per-step code (controllers/native/) with the plant's C functions it calls, for ctypes.
$(BUILD)/libcontrollers.so: $(wildcard controllers/native/*.c) $(wildcard controllers/native/*.h) $(MODEL_SOURCES) $(MODEL_HEADERS)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -I models -I controllers/native -shared -Wl,-z,defs $(wildcard controllers/native/*.c) $(MODEL_SOURCES) -o $@ -lm

# The 2-DOF robot's controllers in C (controllers/robot2dof/*.c) with the plant's linkage and valve functions.
ROBOT_CONTROL_SOURCES := $(wildcard controllers/robot2dof/*.c)
$(BUILD)/librobot2dof.so: $(ROBOT_CONTROL_SOURCES) $(wildcard controllers/robot2dof/*.h) $(MODEL_SOURCES) $(MODEL_HEADERS)
	@mkdir -p $(BUILD)
	$(CC) $(CFLAGS) -I models -I controllers/robot2dof -shared -Wl,-z,defs $(ROBOT_CONTROL_SOURCES) $(MODEL_SOURCES) \
		-o $@ -lm -fvisibility=default

# The model structs' layout and the headers' constants for the Python side (cosim/cstructs.py), from the headers.
$(BUILD)/layout.json: fmus/fmi/layout.c $(MODEL_HEADERS)
	@mkdir -p $(BUILD)
	$(CC) -std=c11 -O2 -Wall -Wextra -Werror -I models fmus/fmi/layout.c -o $(BUILD)/layout
	$(BUILD)/layout > $@ && rm $(BUILD)/layout

# The non-Python FMU importer used by the tests.
$(BUILD)/fmu_host: tests/host/fmu_host.c fmus/fmi/fmi2.h fmus/fmi/fmi3.h
	@mkdir -p $(BUILD)
	$(CC) -std=c99 -O2 -Wall -Wextra -Werror -I fmus/fmi tests/host/fmu_host.c -o $@ -ldl -lm

# --- the rig (hardware/): protocol library, the rig's I/O server, the adapter's client library, their tests ---
.PHONY: hardware
RIG_FLAGS := -std=c99 -O2 -Wall -Wextra -Werror -I hardware
RIG_SERVER_SOURCES := $(wildcard hardware/rig_server/*.c) hardware/protocol.c
# The rig adapter FMU (fmus/rig_adapter/, FMI 2.0 and 3.0) of each plant contract a rig serves, by the rules of
# every FMU: a step model with the contract's variables, built with the protocol client instead of the physics.
# One source folder: the contract comes in as $(BUILD)/rig/<plant>/rig_contract.h, the contract's header without its
# disturbance inputs (a rig's load is the physical world's, no command: cosim/loop.py), and the model identifier
# names the FMU: rig_adapter (the actuator's, the name it always had), rig_adapter_<plant> (the others').
RIG_PLANTS := actuator robot2dof
rig_adapter_name = $(if $(filter actuator,$(1)),rig_adapter,rig_adapter_$(1))
RIG_ADAPTER := $(foreach p,$(RIG_PLANTS),$(BUILD)/$(call rig_adapter_name,$(p)).fmu \
	$(BUILD)/fmi3/$(call rig_adapter_name,$(p)).fmu)
hardware: $(RIG_ADAPTER) $(BUILD)/rig_server $(BUILD)/librig.so $(BUILD)/test_protocol $(BUILD)/rig_bench

$(BUILD)/rig/%/rig_contract.h: fmus/contracts/%.csv fmus/fmi/contract_header.awk
	@mkdir -p $(@D)
	awk -v omit_role=disturbance -v prefix=RIG_CONTRACT -f fmus/fmi/contract_header.awk $< > $@

RIG_ADAPTER_INPUTS := fmus/rig_adapter/config.h fmus/rig_adapter/model.c hardware/rig_client.c hardware/rig_client.h \
	hardware/protocol.c hardware/protocol.h $(FMU_INPUTS)
# $(call rig_adapter,<plant>,<FMI version>,<output folder>): the rules of one adapter FMU
define rig_adapter
$(3)/$(call rig_adapter_name,$(1)).fmu: $(BUILD)/rig/$(1)/rig_contract.h fmus/fmi/fmi$(2)_api.c $(RIG_ADAPTER_INPUTS)
	$$(call fmu,$(2),fmus/rig_adapter,$(3)/$(call rig_adapter_name,$(1)),$(call rig_adapter_name,$(1)))
$(3)/$(call rig_adapter_name,$(1)).fmu: MODEL_SOURCES := hardware/rig_client.c hardware/protocol.c
$(3)/$(call rig_adapter_name,$(1)).fmu: CFLAGS += -I hardware -I $(BUILD)/rig/$(1) \
	-DMODEL_IDENTIFIER=$(call rig_adapter_name,$(1))
endef
$(foreach p,$(RIG_PLANTS),$(eval $(call rig_adapter,$(p),2,$(BUILD)))$(eval $(call rig_adapter,$(p),3,$(BUILD)/fmi3)))

$(BUILD)/rig_server: $(RIG_SERVER_SOURCES) $(wildcard hardware/rig_server/*.h) hardware/protocol.h fmus/fmi/fmi2.h
	@mkdir -p $(BUILD)
	$(CC) $(RIG_FLAGS) -I fmus/fmi $(RIG_SERVER_SOURCES) -o $@ -ldl -lm

# the client (the adapter's side) for ctypes: tests and bench
$(BUILD)/librig.so: hardware/rig_client.c hardware/protocol.c hardware/rig_client.h hardware/protocol.h
	@mkdir -p $(BUILD)
	$(CC) $(RIG_FLAGS) -fPIC -shared -Wl,-z,defs hardware/rig_client.c hardware/protocol.c -o $@ -lm

# the real-time commander of the bench and the watchdog test
$(BUILD)/rig_bench: hardware/rig_bench.c hardware/rig_client.c hardware/protocol.c hardware/rig_client.h hardware/protocol.h
	@mkdir -p $(BUILD)
	$(CC) $(RIG_FLAGS) hardware/rig_bench.c hardware/rig_client.c hardware/protocol.c -o $@ -lm

$(BUILD)/test_protocol: hardware/tests/test_protocol.c hardware/protocol.c hardware/protocol.h
	@mkdir -p $(BUILD)
	$(CC) $(RIG_FLAGS) hardware/tests/test_protocol.c hardware/protocol.c -o $@

test: setup browser fmus test-fmus crosscheck
	$(PY) -m pytest -q

# Every FMU (FMI 2.0 and 3.0) simulated with fmpy and with the C host by its cross-check files, compared with its
# reference result in a tube (cosim/crosscheck.py); plots of failures go to out/crosscheck/.
crosscheck: setup fmus
	$(PY) -m cosim.crosscheck --plots out/crosscheck

bench: setup fmus
	$(PY) -m cosim bench

# The Turkseven & Ueda study with the cached tuned gains (scenarios/tuned/turkseven.toml): out/study/report.html.
study: setup fmus
	$(PY) -m cosim study turkseven --out out/study

demo: setup fmus
	$(PY) -m cosim demo --out out

refs: setup fmus
	$(PY) -m cosim refs

clean:
	rm -rf $(BUILD) out

# --- importers of other tools, for tests/test_interop.py (each test is skipped, saying so, when its tool is absent) ---
# The Rust fmi-sim (crates.io, needs libclang for its FMI headers' bindings) into .tools/; FMI4j comes from Maven
# Central when tests/interop/fmi4j is first built (mvn), Ecos with the test extras (pyproject.toml).
.PHONY: interop-tools
FMI_SIM_VERSION := 0.7.0
interop-tools: .tools/bin/fmi-sim
.tools/bin/fmi-sim:
	@ls /usr/lib/llvm-*/lib/libclang.so >/dev/null 2>&1 || apt-get install -y -q libclang-dev
	cargo install --quiet --locked fmi-sim --version $(FMI_SIM_VERSION) --root .tools
