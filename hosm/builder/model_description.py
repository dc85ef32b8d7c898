"""modelDescription.xml (and buildDescription.xml), written and patched with ElementTree
(never assembled from strings).

:func:`fmi2_cosimulation` and :func:`fmi3_cosimulation` write the FMI 2.0 and FMI 3.0
co-simulation model descriptions of a native FMU from the model's interface table (the same
variables and value references in both), :func:`fmi3_build_description` the FMI 3.0
``sources/buildDescription.xml``; :func:`patch_fmi2` rewrites the GUID and generation date
of one that pythonfmu wrote, and declares its outputs' dependencies.

Model structure
---------------
No output of the project's models depends directly on an input: every model (both backends,
both FMI versions) writes its outputs only when it steps and at the end of initialization,
from its state, and a set of an input (or of a tunable parameter) changes no output until
the next step. So each ``<Output>`` (FMI 2.0: each ``<Outputs><Unknown>``) has
``dependencies=""`` (:data:`OUTPUT_DEPENDENCIES`): at a communication point it depends on
none of the knowns (FMI 2.0, section 2.2.8; FMI 3.0, section 2.4.8). Without the attribute an
importer must assume that every output depends on every input, and two connected FMUs then
form an algebraic loop (OMSimulator reports one and iterates it at each step). FMI 3.0's
``<InitialUnknown>`` (the outputs, ``initial="calculated"``) lists every parameter (the knowns
with ``initial="exact"``) and no input and not ``time``: initialization reads the parameters
only. The parameters are a superset of what each output's equation reads, which the standard
allows (an unlisted known is one the unknown does not depend on); the inputs' absence is
exact. The FMI 2.0 outputs are ``initial="exact"``, so FMI 2.0 has no InitialUnknowns.
``tests/test_model_structure.py`` derives each model's dependencies from its FMUs (both
backends, both versions), one perturbed input at a time, in Initialization Mode and at a
communication point, and holds them equal to these. A model whose output did depend directly
on an input would fail there, and would need its own declaration here.
"""
import datetime
import os
import xml.etree.ElementTree as ET

from .common import BuildError

#: the CoSimulation capabilities of the native FMUs (FMI 2.0, section 4.3.1)
_CS_FLAGS = (("needsExecutionTool", "false"), ("canHandleVariableCommunicationStepSize", "true"),
             ("canInterpolateInputs", "false"), ("maxOutputDerivativeOrder", "0"),
             ("canRunAsynchronuously", "false"), ("canBeInstantiatedOnlyOncePerProcess", "false"),
             ("canNotUseMemoryManagementFunctions", "false"), ("canGetAndSetFMUstate", "true"),
             ("canSerializeFMUstate", "true"), ("providesDirectionalDerivative", "false"))


def value_text(kind, value):
    """An attribute value of FMI type ``kind``: true/false, an integer, or a float's repr.

    Parameters
    ----------
    kind : str
        ``"Real"``, ``"Integer"`` or ``"Boolean"``.
    value : float or int or bool
        The value.
    """
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Integer":
        return str(int(value))
    return repr(float(value))


def to_bytes(root):
    """The document of ``root``, indented, with an XML declaration, as UTF-8 bytes.

    Parameters
    ----------
    root : xml.etree.ElementTree.Element
        The document's root element.
    """
    tree = ET.ElementTree(root)
    ET.indent(tree, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


#: the ``dependencies`` of every output at a communication point (see the module docstring)
OUTPUT_DEPENDENCIES = ""

#: the log categories of the native FMUs (both versions)
LOG_CATEGORIES = (
    ("logStatusError", "an error: what failed, the value and what is allowed (always logged)"),
    ("logStatusDiscard", "a call refused with the instance unchanged (a tunable parameter's "
                         "value the model rejects)"))


def _units(root, rows, extra=()):
    units = sorted({v.unit for v, _ in rows if v.type == "Real" and v.unit} | set(extra))
    if units:
        defs = ET.SubElement(root, "UnitDefinitions")
        for unit in units:
            ET.SubElement(defs, "Unit", {"name": unit})


def _log_categories(root):
    cats = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(cats, "Category", {"name": name, "description": text})


def _bounds(v, typed):
    if v.type != "Boolean":
        for bound in ("min", "max"):
            if getattr(v, bound) is not None:
                typed[bound] = value_text(v.type, getattr(v, bound))


def fmi2_cosimulation(model, guid, description, rows, generator, source_files=("all.c",)):
    """The FMI 2.0 co-simulation modelDescription.xml of a native FMU, as bytes.

    Parameters
    ----------
    model : str
        Model name and model identifier (the binary's name).
    guid : str
    description : str
    rows : sequence of (hosm_core.interface.Variable, start)
        The variables in value-reference order (value reference = index), each with its
        start value (an output's: computed from the parameter defaults).
    generator : str
        ``generationTool``.
    source_files : sequence of str
        The ``<SourceFiles>`` of a source-code FMU.
    """
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model, "guid": guid, "description": description,
        "generationTool": generator, "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {"modelIdentifier": model, **dict(_CS_FLAGS)})
    files = ET.SubElement(cs, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})
    _units(root, rows)
    _log_categories(root)
    variables = ET.SubElement(root, "ModelVariables")
    outputs = []
    for i, (v, start) in enumerate(rows):
        attrs = {"name": v.name, "valueReference": str(i), "description": v.description,
                 "causality": v.causality, "variability": v.variability}
        if v.causality == "output":
            attrs["initial"] = "exact"
            outputs.append(i + 1)
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        typed = {"start": value_text(v.type, start)}
        if v.type == "Real" and v.unit:
            typed["unit"] = v.unit
        _bounds(v, typed)
        ET.SubElement(sv, v.type, typed)
    structure = ET.SubElement(root, "ModelStructure")
    outs = ET.SubElement(structure, "Outputs")
    for index in outputs:
        ET.SubElement(outs, "Unknown", {"index": str(index), "dependencies": OUTPUT_DEPENDENCIES})
    return to_bytes(root)


#: the CoSimulation capabilities of the native FMUs (FMI 3.0, section 4.4.1): a fixed
#: communication step set by the master, no Event Mode, no early return, no clocks; an
#: intermediate update at the end of each step when the importer asks for it
#: (fmu_src/native/hosm_fmi3.c)
_CS3_FLAGS = (("needsExecutionTool", "false"), ("canBeInstantiatedOnlyOncePerProcess", "false"),
              ("canGetAndSetFMUState", "true"), ("canSerializeFMUState", "true"),
              ("providesDirectionalDerivatives", "false"),
              ("providesAdjointDerivatives", "false"),
              ("providesPerElementDependencies", "false"),
              ("canHandleVariableCommunicationStepSize", "true"),
              ("maxOutputDerivativeOrder", "0"), ("providesIntermediateUpdate", "true"),
              ("mightReturnEarlyFromDoStep", "false"),
              ("canReturnEarlyAfterIntermediateUpdate", "false"), ("hasEventMode", "false"),
              ("providesEvaluateDiscreteStates", "false"))

#: the FMI 3.0 type of each interface type
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def fmi3_variable(v, vr, start):
    """The attributes of one FMI 3.0 variable: (element tag, attributes).

    FMI 3.0 (section 2.4.7.4): a parameter is fixed or tunable with ``initial="exact"`` and
    its start; an input has its start and no ``initial`` (a Float64 input is continuous, any
    other type discrete); an output is ``initial="calculated"`` (computed at
    fmi3ExitInitializationMode, so it has no start), listed as an InitialUnknown, and
    ``intermediateUpdate="true"``: it may be read in the intermediate update at the end of a
    step (FMI 3.0, section 4.2.4).

    Parameters
    ----------
    v : hosm_core.interface.Variable
        The interface row.
    vr : int
        Its value reference.
    start : object
        Its start value (ignored for an output).
    """
    attrs = {"name": v.name, "valueReference": str(vr), "description": v.description,
             "causality": v.causality}
    if v.causality == "parameter":
        attrs.update(variability=v.variability, initial="exact", start=value_text(v.type, start))
    elif v.causality == "input":
        attrs["variability"] = "continuous" if v.type == "Real" else "discrete"
        attrs["start"] = value_text(v.type, start)
    else:
        attrs.update(variability="continuous" if v.type == "Real" else "discrete",
                     initial="calculated", intermediateUpdate="true")
    if v.type == "Real" and v.unit:
        attrs["unit"] = v.unit
    _bounds(v, attrs)
    return FMI3_TYPES[v.type], attrs


def fmi3_cosimulation(model, token, description, rows, generator):
    """The FMI 3.0 co-simulation modelDescription.xml of a native FMU, as bytes. The sources
    are listed in ``sources/buildDescription.xml`` (:func:`fmi3_build_description`).

    Parameters
    ----------
    model : str
        Model name and model identifier.
    token : str
        The ``instantiationToken``.
    description : str
    rows : sequence of (hosm_core.interface.Variable, start)
        As :func:`fmi2_cosimulation`'s.
    generator : str
        ``generationTool``.
    """
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": model, "instantiationToken": token,
        "description": description, "generationTool": generator,
        "variableNamingConvention": "structured"})
    ET.SubElement(root, "CoSimulation", {"modelIdentifier": model, **dict(_CS3_FLAGS)})
    _units(root, rows, extra=("s",))
    _log_categories(root)
    variables = ET.SubElement(root, "ModelVariables")
    outputs, parameters = [], []
    for vr, (v, start) in enumerate(rows):
        tag, attrs = fmi3_variable(v, vr, start)
        ET.SubElement(variables, tag, attrs)
        if v.causality == "output":
            outputs.append(vr)
        elif v.causality == "parameter":
            parameters.append(vr)
    # "Exactly one variable of an FMU must be defined as independent" (FMI 3.0, 2.4.7.4):
    # time, after the table's rows so that their value references are those of FMI 2.0
    ET.SubElement(variables, "Float64", {
        "name": "time", "valueReference": str(len(rows)), "causality": "independent",
        "variability": "continuous", "unit": "s",
        "description": "simulation time: the end of the last communication step"})
    structure = ET.SubElement(root, "ModelStructure")
    initial = " ".join(map(str, parameters))  # the parameters, no input (module docstring)
    for kind, dependencies in (("Output", OUTPUT_DEPENDENCIES), ("InitialUnknown", initial)):
        for vr in outputs:
            ET.SubElement(structure, kind, {"valueReference": str(vr),
                                            "dependencies": dependencies})
    return to_bytes(root)


def fmi3_build_description(model, source_files=("all.c",)):
    """``sources/buildDescription.xml`` of an FMI 3.0 source-code FMU (FMI 3.0, section
    2.5.1.1): one C99 source file set, compiled as it is.

    Parameters
    ----------
    model : str
        The model identifier.
    source_files : sequence of str
        The files to compile, in ``sources/``.
    """
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in source_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    return to_bytes(root)


def generation_stamp():
    """``SOURCE_DATE_EPOCH`` as an ISO 8601 UTC time, or None when it is unset."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        return None
    stamp = datetime.datetime.fromtimestamp(int(epoch), datetime.timezone.utc)
    return stamp.isoformat(timespec="seconds").replace("+00:00", "Z")


def patch_fmi2(xml, guid, where, output_dependencies=None):
    """``xml`` (a modelDescription.xml's bytes) with ``guid`` as its GUID, a reproducible
    generation date (:func:`generation_stamp`, or none at all) and, when given, every
    output's ``dependencies`` (pythonfmu writes none).

    Parameters
    ----------
    xml : bytes
        The modelDescription.xml pythonfmu wrote.
    guid : str
        The content GUID.
    where : str or Path
        The FMU, for the message of a document that cannot be read.
    output_dependencies : str, optional
        The ``dependencies`` of every ``<Outputs><Unknown>`` (the project's models:
        :data:`OUTPUT_DEPENDENCIES`); None leaves them as they are.
    """
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        root = ET.fromstring(xml, parser=parser)
    except ET.ParseError as exc:
        raise BuildError(f"{where}: modelDescription.xml does not parse ({exc})") from None
    if root.tag != "fmiModelDescription" or "guid" not in root.attrib:
        raise BuildError(f"{where}: no guid attribute in modelDescription.xml")
    root.set("guid", guid)
    if output_dependencies is not None:
        for unknown in root.iterfind("ModelStructure/Outputs/Unknown"):
            unknown.set("dependencies", output_dependencies)
    root.attrib.pop("generationDateAndTime", None)
    stamp = generation_stamp()
    if stamp is not None:
        root.set("generationDateAndTime", stamp)
    return to_bytes(root)
