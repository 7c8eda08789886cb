/**
 * A token bucket: a sustained rate plus a burst (the signaling server and the relay give one to
 * every connection). Pure; the clock is passed in.
 */
export interface TokenBucket {
  /** Take one token; false when the bucket is empty (the caller drops the message). */
  take(): boolean;
}

export function createTokenBucket(
  perSecond: number,
  burst: number,
  now: () => number = Date.now,
): TokenBucket {
  let tokens = burst,
    last = now();
  return {
    take() {
      const t = now();
      tokens = Math.min(burst, tokens + ((t - last) / 1000) * perSecond);
      last = t;
      if (tokens < 1) return false;
      tokens--;
      return true;
    },
  };
}
