/* qfi_fmi2.h: the FMI 2.0 interface as qfi's FMUs implement it -- the standard's platform
 * types, enumerations, callback structures and the prototypes of the functions an FMU
 * exports, declared from the specification (FMI 2.0.4, sections 2.1 and 3-4).
 *
 * Build with -DQFI_FMI2_STANDARD_HEADERS and the standard's own headers on the include path
 * (FMPy ships them) to compile against those instead: qfi's tests do, to check that these
 * declarations are the standard's. FMI2_FUNCTION_PREFIX, when defined, prefixes every function
 * name (for linking an FMU statically), as the standard's headers do. */
#ifndef QFI_FMI2_H
#define QFI_FMI2_H

#include <stddef.h>

#ifdef QFI_FMI2_STANDARD_HEADERS
#include "fmi2Functions.h"
#else

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

#define fmi2True 1
#define fmi2False 0
#define fmi2TypesPlatform "default"
#define fmi2Version "2.0"

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef struct {
    fmi2Boolean newDiscreteStatesNeeded;
    fmi2Boolean terminateSimulation;
    fmi2Boolean nominalsOfContinuousStatesChanged;
    fmi2Boolean valuesOfContinuousStatesChanged;
    fmi2Boolean nextEventTimeDefined;
    fmi2Real nextEventTime;
} fmi2EventInfo;

#ifdef FMI2_FUNCTION_PREFIX
#define QFI_FMI2_PASTE(a, b) a##b
#define QFI_FMI2_JOIN(a, b) QFI_FMI2_PASTE(a, b)
#define QFI_FMI2_NAME(name) QFI_FMI2_JOIN(FMI2_FUNCTION_PREFIX, name)
#else
#define QFI_FMI2_NAME(name) name
#endif

#define fmi2GetTypesPlatform QFI_FMI2_NAME(fmi2GetTypesPlatform)
#define fmi2GetVersion QFI_FMI2_NAME(fmi2GetVersion)
#define fmi2SetDebugLogging QFI_FMI2_NAME(fmi2SetDebugLogging)
#define fmi2Instantiate QFI_FMI2_NAME(fmi2Instantiate)
#define fmi2FreeInstance QFI_FMI2_NAME(fmi2FreeInstance)
#define fmi2SetupExperiment QFI_FMI2_NAME(fmi2SetupExperiment)
#define fmi2EnterInitializationMode QFI_FMI2_NAME(fmi2EnterInitializationMode)
#define fmi2ExitInitializationMode QFI_FMI2_NAME(fmi2ExitInitializationMode)
#define fmi2Terminate QFI_FMI2_NAME(fmi2Terminate)
#define fmi2Reset QFI_FMI2_NAME(fmi2Reset)
#define fmi2GetReal QFI_FMI2_NAME(fmi2GetReal)
#define fmi2GetInteger QFI_FMI2_NAME(fmi2GetInteger)
#define fmi2GetBoolean QFI_FMI2_NAME(fmi2GetBoolean)
#define fmi2GetString QFI_FMI2_NAME(fmi2GetString)
#define fmi2SetReal QFI_FMI2_NAME(fmi2SetReal)
#define fmi2SetInteger QFI_FMI2_NAME(fmi2SetInteger)
#define fmi2SetBoolean QFI_FMI2_NAME(fmi2SetBoolean)
#define fmi2SetString QFI_FMI2_NAME(fmi2SetString)
#define fmi2GetFMUstate QFI_FMI2_NAME(fmi2GetFMUstate)
#define fmi2SetFMUstate QFI_FMI2_NAME(fmi2SetFMUstate)
#define fmi2FreeFMUstate QFI_FMI2_NAME(fmi2FreeFMUstate)
#define fmi2SerializedFMUstateSize QFI_FMI2_NAME(fmi2SerializedFMUstateSize)
#define fmi2SerializeFMUstate QFI_FMI2_NAME(fmi2SerializeFMUstate)
#define fmi2DeSerializeFMUstate QFI_FMI2_NAME(fmi2DeSerializeFMUstate)
#define fmi2GetDirectionalDerivative QFI_FMI2_NAME(fmi2GetDirectionalDerivative)
#define fmi2EnterEventMode QFI_FMI2_NAME(fmi2EnterEventMode)
#define fmi2NewDiscreteStates QFI_FMI2_NAME(fmi2NewDiscreteStates)
#define fmi2EnterContinuousTimeMode QFI_FMI2_NAME(fmi2EnterContinuousTimeMode)
#define fmi2CompletedIntegratorStep QFI_FMI2_NAME(fmi2CompletedIntegratorStep)
#define fmi2SetTime QFI_FMI2_NAME(fmi2SetTime)
#define fmi2SetContinuousStates QFI_FMI2_NAME(fmi2SetContinuousStates)
#define fmi2GetDerivatives QFI_FMI2_NAME(fmi2GetDerivatives)
#define fmi2GetEventIndicators QFI_FMI2_NAME(fmi2GetEventIndicators)
#define fmi2GetContinuousStates QFI_FMI2_NAME(fmi2GetContinuousStates)
#define fmi2GetNominalsOfContinuousStates QFI_FMI2_NAME(fmi2GetNominalsOfContinuousStates)
#define fmi2SetRealInputDerivatives QFI_FMI2_NAME(fmi2SetRealInputDerivatives)
#define fmi2GetRealOutputDerivatives QFI_FMI2_NAME(fmi2GetRealOutputDerivatives)
#define fmi2DoStep QFI_FMI2_NAME(fmi2DoStep)
#define fmi2CancelStep QFI_FMI2_NAME(fmi2CancelStep)
#define fmi2GetStatus QFI_FMI2_NAME(fmi2GetStatus)
#define fmi2GetRealStatus QFI_FMI2_NAME(fmi2GetRealStatus)
#define fmi2GetIntegerStatus QFI_FMI2_NAME(fmi2GetIntegerStatus)
#define fmi2GetBooleanStatus QFI_FMI2_NAME(fmi2GetBooleanStatus)
#define fmi2GetStringStatus QFI_FMI2_NAME(fmi2GetStringStatus)

#if defined(_WIN32)
#define FMI2_Export __declspec(dllexport)
#else
#define FMI2_Export __attribute__((visibility("default")))
#endif

/* Common to both kinds (section 2.1). */
FMI2_Export const char *fmi2GetTypesPlatform(void);
FMI2_Export const char *fmi2GetVersion(void);
FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
FMI2_Export fmi2Component fmi2Instantiate(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                          fmi2Boolean, fmi2Boolean);
FMI2_Export void fmi2FreeInstance(fmi2Component);
FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component);
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component);
FMI2_Export fmi2Status fmi2Terminate(fmi2Component);
FMI2_Export fmi2Status fmi2Reset(fmi2Component);
FMI2_Export fmi2Status fmi2GetReal(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
FMI2_Export fmi2Status fmi2GetString(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
FMI2_Export fmi2Status fmi2SetReal(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
FMI2_Export fmi2Status fmi2SetString(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component, fmi2FMUstate *);
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component, fmi2FMUstate);
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component, fmi2FMUstate *);
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component, fmi2FMUstate, size_t *);
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component, const fmi2ValueReference[], size_t,
                                                    const fmi2ValueReference[], size_t, const fmi2Real[], fmi2Real[]);

/* Model Exchange (section 3.2). */
FMI2_Export fmi2Status fmi2EnterEventMode(fmi2Component);
FMI2_Export fmi2Status fmi2NewDiscreteStates(fmi2Component, fmi2EventInfo *);
FMI2_Export fmi2Status fmi2EnterContinuousTimeMode(fmi2Component);
FMI2_Export fmi2Status fmi2CompletedIntegratorStep(fmi2Component, fmi2Boolean, fmi2Boolean *, fmi2Boolean *);
FMI2_Export fmi2Status fmi2SetTime(fmi2Component, fmi2Real);
FMI2_Export fmi2Status fmi2SetContinuousStates(fmi2Component, const fmi2Real[], size_t);
FMI2_Export fmi2Status fmi2GetDerivatives(fmi2Component, fmi2Real[], size_t);
FMI2_Export fmi2Status fmi2GetEventIndicators(fmi2Component, fmi2Real[], size_t);
FMI2_Export fmi2Status fmi2GetContinuousStates(fmi2Component, fmi2Real[], size_t);
FMI2_Export fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component, fmi2Real[], size_t);

/* Co-Simulation (section 4.2). */
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component, const fmi2ValueReference[], size_t,
                                                   const fmi2Integer[], const fmi2Real[]);
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component, const fmi2ValueReference[], size_t,
                                                    const fmi2Integer[], fmi2Real[]);
FMI2_Export fmi2Status fmi2DoStep(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component);
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component, const fmi2StatusKind, fmi2Status *);
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component, const fmi2StatusKind, fmi2Real *);
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component, const fmi2StatusKind, fmi2Integer *);
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component, const fmi2StatusKind, fmi2String *);

#endif /* QFI_FMI2_STANDARD_HEADERS */
#endif /* QFI_FMI2_H */
