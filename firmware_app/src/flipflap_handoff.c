// SPDX-License-Identifier: MIT
/**
 * flipflap handoff: single-producer single-consumer request slot plus a
 * status word. Both tasks run on one core; the C11 acquire/release pairs
 * keep the compiler (and the bus) from reordering the slot's payload around
 * the sequence numbers that hand its ownership over.
 */
#include <string.h>

#include "flipflap_handoff.h"

static flipflapHandoff_t shared;

#define STATUS_ACTIVE_BIT (1u << 16)
#define STATUS_HANDBACK_BIT (1u << 17)
#define STATUS_CAUSE_SHIFT 18
#define STATUS_CAUSE_MASK 0x7u
#define STATUS_BEAT_SHIFT 21
#define STATUS_BEAT_MASK (FLIPFLAP_BEAT_WRAP - 1u)

_Static_assert(FLIPFLAP_CAUSE_COUNT <= STATUS_CAUSE_MASK + 1u, "cause must fit its 3 bits");
_Static_assert(STATUS_BEAT_SHIFT + 11 <= 32, "beat must fit the word");

flipflapHandoff_t *flipflapHandoffShared(void)
{
  return &shared;
}

void flipflapHandoffInit(flipflapHandoff_t *handoff)
{
  atomic_init(&handoff->postSeq, 0u);
  atomic_init(&handoff->takeSeq, 0u);
  atomic_init(&handoff->status, 0u);
  handoff->request = FLIPFLAP_REQUEST_NONE;
  memset(&handoff->config, 0, sizeof(handoff->config));
  atomic_init(&handoff->hoverThrust, 0u);
  atomic_init(&handoff->notes, 0u);
  handoff->probeMs = 0u;
  atomic_init(&handoff->probeLeftMs, 0u);
  atomic_init(&handoff->probeCuts, 0u);
  atomic_init(&handoff->probeCutUs, 0u);
  atomic_init(&handoff->stillMs, 0u);
  atomic_init(&handoff->quietMs, FLIPFLAP_QUIET_MS_MAX);
  atomic_init(&handoff->sideAccPeakMg, 0u);
  atomic_init(&handoff->heightMm, 0);
  atomic_init(&handoff->phaseHead, 0u);
  atomic_init(&handoff->phaseTail, 0u);
}

bool flipflapHandoffIsPending(const flipflapHandoff_t *handoff)
{
  const unsigned int posted = atomic_load_explicit(&handoff->postSeq,
                                                   memory_order_relaxed);
  const unsigned int taken = atomic_load_explicit(&handoff->takeSeq,
                                                  memory_order_acquire);
  return posted != taken;
}

flipflapRequest_t flipflapHandoffPending(const flipflapHandoff_t *handoff)
{
  const unsigned int posted = atomic_load_explicit(&handoff->postSeq, memory_order_acquire);
  const unsigned int taken = atomic_load_explicit(&handoff->takeSeq, memory_order_relaxed);
  return (posted == taken) ? FLIPFLAP_REQUEST_NONE : (flipflapRequest_t)handoff->request;
}

bool flipflapHandoffPost(flipflapHandoff_t *handoff, flipflapRequest_t request,
                         const ffConfig_t *config)
{
  if (flipflapHandoffIsPending(handoff)) {
    return false;
  }
  handoff->request = (uint8_t)request;
  if (request == FLIPFLAP_REQUEST_START && config != NULL) {
    handoff->config = *config;
  }
  const unsigned int posted = atomic_load_explicit(&handoff->postSeq, memory_order_relaxed);
  atomic_store_explicit(&handoff->postSeq, posted + 1u, memory_order_release);
  return true;
}

bool flipflapHandoffPostProbe(flipflapHandoff_t *handoff, uint8_t probeMs)
{
  if (flipflapHandoffIsPending(handoff)) {
    return false;
  }
  // Written while the app owns the slot; the post's release publishes it with the request.
  handoff->probeMs = probeMs;
  return flipflapHandoffPost(handoff, FLIPFLAP_REQUEST_PROBE, NULL);
}

flipflapRequest_t flipflapHandoffTake(flipflapHandoff_t *handoff, ffConfig_t *config)
{
  const unsigned int posted = atomic_load_explicit(&handoff->postSeq, memory_order_acquire);
  const unsigned int taken = atomic_load_explicit(&handoff->takeSeq, memory_order_relaxed);
  if (posted == taken) {
    return FLIPFLAP_REQUEST_NONE;
  }
  const flipflapRequest_t request = (flipflapRequest_t)handoff->request;
  if (request == FLIPFLAP_REQUEST_START && config != NULL) {
    *config = handoff->config;
  }
  atomic_store_explicit(&handoff->takeSeq, posted, memory_order_release);
  return request;
}

void flipflapHandoffPublish(flipflapHandoff_t *handoff, const flipflapStatus_t *status)
{
  unsigned int word = (unsigned int)status->phase | ((unsigned int)status->abortReason << 8);
  if (status->active) {
    word |= STATUS_ACTIVE_BIT;
  }
  if (status->handedBack) {
    word |= STATUS_HANDBACK_BIT;
  }
  word |= ((unsigned int)status->cause & STATUS_CAUSE_MASK) << STATUS_CAUSE_SHIFT;
  word |= ((unsigned int)status->beat & STATUS_BEAT_MASK) << STATUS_BEAT_SHIFT;
  atomic_store_explicit(&handoff->status, word, memory_order_release);
}

void flipflapHandoffStatus(const flipflapHandoff_t *handoff, flipflapStatus_t *status)
{
  const unsigned int word = atomic_load_explicit(&handoff->status,
                                                 memory_order_acquire);
  status->phase = (uint8_t)(word & 0xffu);
  status->abortReason = (uint8_t)((word >> 8) & 0xffu);
  status->active = (word & STATUS_ACTIVE_BIT) != 0u;
  status->handedBack = (word & STATUS_HANDBACK_BIT) != 0u;
  status->cause = (uint8_t)((word >> STATUS_CAUSE_SHIFT) & STATUS_CAUSE_MASK);
  status->beat = (uint16_t)((word >> STATUS_BEAT_SHIFT) & STATUS_BEAT_MASK);
}

bool flipflapHandoffPushPhase(flipflapHandoff_t *handoff, uint8_t phase, uint32_t tick)
{
  const unsigned int head = atomic_load_explicit(&handoff->phaseHead, memory_order_relaxed);
  const unsigned int tail = atomic_load_explicit(&handoff->phaseTail, memory_order_acquire);
  if (head - tail >= FLIPFLAP_PHASE_QUEUE) {
    return false;
  }
  handoff->phaseQueued[head % FLIPFLAP_PHASE_QUEUE] = phase;
  handoff->tickQueued[head % FLIPFLAP_PHASE_QUEUE] = tick;
  atomic_store_explicit(&handoff->phaseHead, head + 1u, memory_order_release);
  return true;
}

bool flipflapHandoffPopPhase(flipflapHandoff_t *handoff, uint8_t *phase, uint32_t *tick)
{
  const unsigned int tail = atomic_load_explicit(&handoff->phaseTail, memory_order_relaxed);
  const unsigned int head = atomic_load_explicit(&handoff->phaseHead, memory_order_acquire);
  if (head == tail) {
    return false;
  }
  *phase = handoff->phaseQueued[tail % FLIPFLAP_PHASE_QUEUE];
  *tick = handoff->tickQueued[tail % FLIPFLAP_PHASE_QUEUE];
  atomic_store_explicit(&handoff->phaseTail, tail + 1u, memory_order_release);
  return true;
}
