/** The tests' Orthanc is the demo's (scripts/orthanc.ts): one launcher, one configuration. */
export * from '../../scripts/orthanc.ts';
