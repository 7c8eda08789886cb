/** A call refused by the IPC contract's argument checks (ipc.ts, pacsContract.ts). Pure. */
export class IpcArgumentError extends Error {}
