// celwater — SIGINT and SIGTERM set a flag instead of ending the process: the frames in flight
// stop (the effect through its interrupter) or finish, and no file is left half written.
#ifndef CELWATER_CLI_STOP_H
#define CELWATER_CLI_STOP_H

#include <celwater/effect.h>

namespace celwater::cli {

void installStopSignals();
bool stopRequested();

class SignalInterrupter : public Interrupter {
public:
    bool wasInterrupted() const override { return stopRequested(); }
};

}  // namespace celwater::cli

#endif
