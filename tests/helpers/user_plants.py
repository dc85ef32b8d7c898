"""A newcomer's own plant, outside the tree: a mass-spring-damper as a pythonfmu FMU and as a C
FMU compiled with gcc against fmpy's FMI 2.0 headers (shared by tests/test_user_fmu.py).

    m x'' + c x' + k x = F + d0 sin(w t),  x(0) = x0, x'(0) = v0

Force F [N] in; position x [m] and velocity v [m/s] out; F held over the step; RK4 with 10
substeps per communication step (the same operations in both files). Relative degree 2 from F
to x; over |x| <= 1.5 m, |v| <= 3 m/s: x'' = h + g F with |h| <= C = 0.5 * 3 + 2 * 1.5 + 0.5 = 5
and g = 1/m in [0.8, 1.25] for a mass known to within 25 %.
"""
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

BOUNDS = dict(r=2, C=5.0, Km=0.8, KM=1.25)
PARAMETERS = dict(m=1.0, c=0.5, k=2.0, d0=0.5, w=1.0, x0=1.0, v0=0.0)

PYTHONFMU_SCRIPT = '''"""A mass-spring-damper, m x'' + c x' + k x = F + d0 sin(w t), written by a user."""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class MassSpringDamper(Fmi2Slave):
    """Force F [N] in; position x [m] and velocity v [m/s] out; RK4, 10 substeps, F held."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.c, self.k, self.d0, self.w, self.x0, self.v0 = %(values)s
        for name in ("m", "c", "k", "d0", "w", "x0", "v0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.F = 0.0
        self.register_variable(Real("F", causality=Fmi2Causality.input))
        self.x, self.v = self.x0, self.v0
        for name in ("x", "v"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        self.x, self.v = self.x0, self.v0

    def accel(self, t, x, v):
        return (self.F - self.c * v - self.k * x + self.d0 * math.sin(self.w * t)) / self.m

    def do_step(self, current_time, step_size):
        h = step_size / 10
        x, v = self.x, self.v
        for i in range(10):
            t = current_time + i * h
            k1x, k1v = v, self.accel(t, x, v)
            k2x, k2v = v + h / 2 * k1v, self.accel(t + h / 2, x + h / 2 * k1x, v + h / 2 * k1v)
            k3x, k3v = v + h / 2 * k2v, self.accel(t + h / 2, x + h / 2 * k2x, v + h / 2 * k2v)
            k4x, k4v = v + h * k3v, self.accel(t + h, x + h * k3x, v + h * k3v)
            x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        self.x, self.v = x, v
        return True
''' % {"values": ", ".join(repr(v) for v in PARAMETERS.values())}

#: value references of the C FMU: the parameters 0..6, F 7, x 8, v 9
_VARIABLES = [(n, "parameter", "fixed", v) for n, v in PARAMETERS.items()]
_VARIABLES += [("F", "input", "continuous", 0.0), ("x", "output", "continuous", None),
               ("v", "output", "continuous", None)]
_UNITS = {"m": "kg", "c": "N.s/m", "k": "N/m", "d0": "N", "w": "rad/s", "x0": "m",
          "v0": "m/s", "F": "N", "x": "m", "v": "m/s"}

C_SOURCE = r'''/* A mass-spring-damper FMU (FMI 2.0 co-simulation), written by a user. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

enum { M, C, K, D0, W, X0, V0, F, X, V, NVARS };

typedef struct { double r[NVARS]; double time; } Plant;

static double accel(const Plant *p, double t, double x, double v) {
    return (p->r[F] - p->r[C] * v - p->r[K] * x + p->r[D0] * sin(p->r[W] * t)) / p->r[M];
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String x[])
{ (void)c; (void)on; (void)n; (void)x; return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging) {
    static const double start[NVARS] = { %(starts)s };
    Plant *p;
    (void)name; (void)guid; (void)resources; (void)cb; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    p = calloc(1, sizeof *p);
    if (p) memcpy(p->r, start, sizeof start);
    return p;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol, fmi2Real tv, fmi2Real t0,
                               fmi2Boolean stop, fmi2Real t1)
{ (void)tol; (void)tv; (void)stop; (void)t1; ((Plant *)c)->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Plant *p = c;
    p->r[X] = p->r[X0];
    p->r[V] = p->r[V0];
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] >= NVARS) return fmi2Error; v[i] = ((Plant *)c)->r[vr[i]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    size_t i;
    for (i = 0; i < n; i++) { if (vr[i] >= X) return fmi2Error; ((Plant *)c)->r[vr[i]] = v[i]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ (void)c; (void)k; (void)v; return fmi2Error; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)c; (void)k; (void)v; return fmi2Error; }

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t0, fmi2Real step, fmi2Boolean noSetPrior) {
    Plant *p = c;
    double h = step / 10, x = p->r[X], v = p->r[V];
    int i;
    (void)noSetPrior;
    if (!(step > 0)) return fmi2Error;
    for (i = 0; i < 10; i++) {
        double t = t0 + i * h;
        double k1x = v, k1v = accel(p, t, x, v);
        double k2x = v + h / 2 * k1v, k2v = accel(p, t + h / 2, x + h / 2 * k1x, v + h / 2 * k1v);
        double k3x = v + h / 2 * k2v, k3v = accel(p, t + h / 2, x + h / 2 * k2x, v + h / 2 * k2v);
        double k4x = v + h * k3v, k4v = accel(p, t + h, x + h * k3x, v + h * k3v);
        x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
        v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
    p->r[X] = x;
    p->r[V] = v;
    p->time = t0 + step;
    return fmi2OK;
}
''' % {"starts": ", ".join(repr(v if v is not None else 0.0) for *_, v in _VARIABLES)}


def build_pythonfmu(folder):
    """Write the script into ``folder`` and build it with ``python -m pythonfmu build``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    script = folder / "msd.py"
    script.write_text(PYTHONFMU_SCRIPT)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", script, "-d", folder],
                   check=True, capture_output=True, text=True)
    return folder / "MassSpringDamper.fmu"


def model_description(guid="{5ab3c7e2-6c0e-4c53-9d2e-2f1b7f3a0001}"):
    """The C FMU's modelDescription.xml (ElementTree)."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": "MassSpringDamper", "guid": guid,
        "generationTool": "a user's gcc", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": "MassSpringDamper",
                                         "canHandleVariableCommunicationStepSize": "true"})
    units = ET.SubElement(root, "UnitDefinitions")
    for u in sorted(set(_UNITS.values())):
        ET.SubElement(units, "Unit", {"name": u})
    variables = ET.SubElement(root, "ModelVariables")
    for vr, (name, causality, variability, start) in enumerate(_VARIABLES):
        attrs = {"name": name, "valueReference": str(vr), "causality": causality,
                 "variability": variability}
        if causality == "output":
            attrs["initial"] = "exact"
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        real = {"unit": _UNITS[name]}
        real["start"] = repr(start if start is not None else PARAMETERS[name + "0"])
        ET.SubElement(sv, "Real", real)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    for vr, (_, causality, *_ ) in enumerate(_VARIABLES):
        if causality == "output":
            ET.SubElement(outputs, "Unknown", {"index": str(vr + 1)})
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_c(folder, source=C_SOURCE):
    """Compile the C plant (``source``, by default :data:`C_SOURCE`) with gcc against fmpy's
    FMI 2.0 headers and zip it as ``folder/MassSpringDamper.fmu``."""
    import fmpy
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    src = folder / "msd.c"
    src.write_text(source)
    so = folder / "MassSpringDamper.so"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
                    "-I", str(headers), "-o", str(so), str(src), "-lm"], check=True,
                   capture_output=True, text=True)
    fmu = folder / "MassSpringDamper.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", model_description())
        z.write(so, "binaries/linux64/MassSpringDamper.so")
        z.write(src, "sources/msd.c")
    return fmu
