-- The store's tables as release 0.1 created them on sqlite (Base.metadata.create_all of app/core/db.py
-- at commit 42931b2, unchanged since): the database an operator of that release upgrades in place.

CREATE TABLE cases (
	id VARCHAR(32) NOT NULL,
	owner VARCHAR(64),
	name VARCHAR(200) NOT NULL,
	document JSON NOT NULL,
	created_at DATETIME NOT NULL,
	PRIMARY KEY (id)
);

CREATE INDEX ix_cases_owner ON cases (owner);

CREATE TABLE locks (
	name VARCHAR(64) NOT NULL,
	holder VARCHAR(200) NOT NULL,
	expires_at DATETIME NOT NULL,
	PRIMARY KEY (name)
);

CREATE TABLE studies (
	id VARCHAR(32) NOT NULL,
	owner VARCHAR(64),
	owner_key VARCHAR(64) NOT NULL,
	name VARCHAR(200) NOT NULL,
	document JSON NOT NULL,
	idempotency_key VARCHAR(200),
	request_hash VARCHAR(64),
	created_at DATETIME NOT NULL,
	PRIMARY KEY (id),
	UNIQUE (owner_key, idempotency_key)
);

CREATE INDEX ix_studies_created_at ON studies (created_at);

CREATE INDEX ix_studies_owner_created ON studies (owner, created_at);

CREATE TABLE jobs (
	id VARCHAR(32) NOT NULL,
	case_id VARCHAR(32) NOT NULL,
	owner VARCHAR(64),
	owner_key VARCHAR(64) NOT NULL,
	status VARCHAR(16) NOT NULL,
	speeds JSON NOT NULL,
	total INTEGER NOT NULL,
	summary JSON NOT NULL,
	size FLOAT NOT NULL,
	error TEXT,
	idempotency_key VARCHAR(200),
	request_hash VARCHAR(64),
	created_at DATETIME NOT NULL,
	started_at DATETIME,
	finished_at DATETIME,
	PRIMARY KEY (id),
	UNIQUE (owner_key, idempotency_key),
	FOREIGN KEY(case_id) REFERENCES cases (id)
);

CREATE INDEX ix_jobs_created_at ON jobs (created_at);

CREATE INDEX ix_jobs_owner_created ON jobs (owner, created_at);

CREATE INDEX ix_jobs_status ON jobs (status);

CREATE TABLE blocks (
	id INTEGER NOT NULL,
	job_id VARCHAR(32) NOT NULL,
	"index" INTEGER NOT NULL,
	lo INTEGER NOT NULL,
	hi INTEGER NOT NULL,
	state VARCHAR(16) NOT NULL,
	task_id VARCHAR(64),
	owner VARCHAR(200),
	leased_at DATETIME,
	heartbeat_at DATETIME,
	attempts INTEGER NOT NULL,
	sent_at DATETIME,
	sends INTEGER NOT NULL,
	error TEXT,
	PRIMARY KEY (id),
	UNIQUE (job_id, "index"),
	FOREIGN KEY(job_id) REFERENCES jobs (id)
);

CREATE INDEX ix_blocks_job_id ON blocks (job_id);

CREATE INDEX ix_blocks_state ON blocks (state);

CREATE TABLE speed_results (
	job_id VARCHAR(32) NOT NULL,
	speed_index INTEGER NOT NULL,
	speed FLOAT NOT NULL,
	result JSON NOT NULL,
	stored_at DATETIME NOT NULL,
	PRIMARY KEY (job_id, speed_index),
	FOREIGN KEY(job_id) REFERENCES jobs (id)
);

CREATE TABLE study_jobs (
	study_id VARCHAR(32) NOT NULL,
	"index" INTEGER NOT NULL,
	label VARCHAR(100) NOT NULL,
	job_id VARCHAR(32) NOT NULL,
	PRIMARY KEY (study_id, "index"),
	FOREIGN KEY(study_id) REFERENCES studies (id),
	FOREIGN KEY(job_id) REFERENCES jobs (id)
);

CREATE INDEX ix_study_jobs_job_id ON study_jobs (job_id);
