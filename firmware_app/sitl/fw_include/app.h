/* Host stand-in: the app entry point. */
#ifndef FAKE_APP_H
#define FAKE_APP_H

void appMain(void);

#endif
