/* Host stand-in: the planner's states (modules/interface/planner.h:47-57). */
#ifndef FAKE_PLANNER_H
#define FAKE_PLANNER_H

enum trajectory_state {
  TRAJECTORY_STATE_IDLE = 0,      /* motors off */
  TRAJECTORY_STATE_FLYING = 1,    /* follow a trajectory, then hover at its end */
  TRAJECTORY_STATE_LANDING = 3,   /* follow a trajectory, motors off at its end */
  TRAJECTORY_STATE_DISABLED = 4,  /* no setpoints, not wanting motors off */
};

#endif
